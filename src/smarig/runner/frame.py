"""The per-frame signal path, in one place: frame in -> sample, controller output, duties, row.

:class:`FrameProcessor` holds everything a frame goes through between the
link and the command: taps (counts) -> volts -> resistance (eq. 3-1,
:meth:`smarig.signal.Calibration.resistance`) -> Butterworth filter per wire
-> :class:`~smarig.control.Sample` -> controller -> heat budget and
interlocks -> the duties to command -> the frames.csv row, in the column order of
:func:`smarig.record.writer.frame_row`'s parts (checked when this module
loads). It reads no clock, no port and no file: the run loop (:mod:`smarig.runner.loop`) polls, sends, writes and
observes around it, and the fit's synthetic runs (:mod:`smarig.fit.synth`)
and in-process closed loops drive it with frames they make themselves.

Build one from a loaded recipe with :meth:`FrameProcessor.from_recipe`, or
from its parts (a :class:`~smarig.signal.Calibration`, filters, a controller)
with the constructor.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from smarig.control import Controller, Output, Sample
from smarig.control.heat_budget import HeatSupervisor
from smarig.errors import InterlockTripped
from smarig.recipe import LoadedRecipe
from smarig.record.writer import RowHead, RowTail, WireCells
from smarig.runner.interlocks import Interlocks, heat_limits
from smarig.runner.modes import build_controller
from smarig.signal import Calibration, StreamingButter, WireCalibration
from smarig.signal.calibration import MIN_SENSE_V
from smarig.types import PWM_MAX, SUPPLY_V, Flags, Frame, fast_new, quick_init


@quick_init
@dataclass(frozen=True, slots=True)
class Step:
    """What one frame gave.

    Attributes
    ----------
    sample : Sample
        The derived signals the controller saw.
    output : Output
        The controller's answer.
    duties : tuple of int
        PWM counts to command now (0 once the run's duration is reached or the
        controller is done), one per wire.
    row : list
        The frames.csv row, in :func:`smarig.record.frame_columns` order.
    """

    sample: Sample
    output: Output
    duties: tuple[int, ...]
    row: list[Any]


def recipe_calibration(loaded: LoadedRecipe) -> Calibration:
    """The counts -> units constants of a recipe (``calibration`` and the wires' shunts)."""
    recipe = loaded.recipe
    rc = recipe.calibration
    return Calibration(
        wires=tuple(WireCalibration(w.name, w.r_shunt_ohm) for w in recipe.rig.wires),
        vref_v=rc.vref_v,
        adc_max=rc.adc_max,
        disp_mm_per_v=rc.disp_mm_per_v,
        load_n_per_v=rc.load_n_per_v,
        load_zero_v=rc.load_zero_v,
    )


class FrameProcessor:
    """The pure per-frame path of a run (module docstring).

    Parameters
    ----------
    cal : Calibration
        Counts -> volts, ohm, mm, N; one :class:`WireCalibration` per wire.
    filters : sequence of StreamingButter
        One resistance filter per wire (state is kept between frames).
    controller : Controller
    duration_s : float, s
        Duties are 0 from this device time on (``math.inf``: never).
    interlocks : Interlocks or None
        Per-frame checks on the commanded duties and resistances (raise
        :class:`~smarig.errors.InterlockTripped`); None: none.
    heat : HeatSupervisor or None
        Per-wire heat budget (raises :class:`InterlockTripped` when exceeded); None: none.

    Attributes
    ----------
    heat : HeatSupervisor or None
    interlocks : Interlocks or None
    controller : Controller
    """

    def __init__(
        self,
        cal: Calibration,
        filters: Sequence[StreamingButter],
        controller: Controller,
        duration_s: float = math.inf,
        interlocks: Interlocks | None = None,
        heat: HeatSupervisor | None = None,
    ) -> None:
        self.cal = cal
        self.n = len(cal.wires)
        if len(filters) != self.n:
            raise ValueError(f"FrameProcessor: {len(filters)} filter(s) for {self.n} wire(s)")
        self.filters = list(filters)
        self.controller = controller
        self.duration_s = duration_s
        self.interlocks = interlocks
        self.heat = heat
        self._vscale = cal.vref_v / cal.adc_max
        self._shunts = [w.r_shunt_ohm for w in cal.wires]
        self._zero_v: float | None = None
        self._last_cmd: tuple[int, ...] = (0,) * self.n
        # a controller's own per-frame columns (e.g. the tracking mode's model state),
        # written after the standard ones
        self.extra_columns: tuple[str, ...] = tuple(getattr(controller, "extra_columns", ()))
        self._n_extra = len(self.extra_columns)

    @classmethod
    def from_recipe(
        cls,
        loaded: LoadedRecipe,
        duration_s: float | None = None,
        controller: Controller | None = None,
    ) -> FrameProcessor:
        """The processor a run of ``loaded`` uses: its calibration, filter, controller
        (built from the recipe's mode unless given), interlocks and heat budget.

        ``duration_s`` overrides the recipe's ``duration_s``.
        """
        recipe = loaded.recipe
        wires = recipe.wire_names()
        f = recipe.filter
        fs = float(recipe.rig.sample_rate_hz)
        return cls(
            recipe_calibration(loaded),
            [StreamingButter(f.order, f.cutoff_hz, fs) for _ in wires],
            controller if controller is not None else build_controller(loaded),
            duration_s=recipe.duration_s if duration_s is None else duration_s,
            interlocks=Interlocks(recipe.interlocks, wires),
            heat=HeatSupervisor(heat_limits(recipe), wires),
        )

    @property
    def last_duties(self) -> tuple[int, ...]:
        """The duties of the last :meth:`step` (0 before the first)."""
        return self._last_cmd

    def step(self, frame: Frame, t_s: float) -> Step:
        """Process one frame taken at device time ``t_s`` (s since the run's first frame).

        Raises :class:`~smarig.errors.InterlockTripped` when the heat budget or
        an interlock trips (nothing is commanded then: the caller stops safely).
        """
        # Written for speed (it runs once per frame of every run): the row is built in
        # place, in the order of WireCells / RowHead / RowTail (checked at import below).
        n = self.n
        vscale = self._vscale
        shunts = self._shunts
        filters = self.filters
        taps = frame.taps
        fd = frame.duties
        cells = []  # per wire: c1, c2, c3, v1, v2, v3, r_raw_ohm, r_ohm
        r_f = []
        r_r = []
        for k in range(n):
            c1, c2, c3 = taps[k]
            v1, v2, v3 = c1 * vscale, c2 * vscale, c3 * vscale
            # Calibration.resistance (eq. 3-1), written out
            sense = v2 - v3
            r = math.nan if sense < MIN_SENSE_V else shunts[k] * (v1 - v2) / sense
            f = filters[k](r)
            cells.append((c1, c2, c3, v1, v2, v3, r, f))
            r_r.append(r)
            r_f.append(f)
        heat = self.heat
        if heat is not None:
            # what heated each wire since the previous frame: the larger of what
            # was commanded and what the device says it applied (usually the same)
            last = self._last_cmd
            trip = heat.update(t_s, fd if fd == last else
                               [fd[k] if fd[k] > last[k] else last[k] for k in range(n)], r_f)
            if trip is not None:
                raise InterlockTripped(trip)
        cal = self.cal
        disp = frame.disp
        load = frame.load
        disp_v = disp * vscale
        zero_v = self._zero_v
        if zero_v is None:
            zero_v = self._zero_v = disp_v
        disp_mm = (disp_v - zero_v) * cal.disp_mm_per_v
        force = (load * vscale - cal.load_zero_v) * cal.load_n_per_v
        r_ft = tuple(r_f)
        r_rt = tuple(r_r)
        sample = _new_sample(t_s, r_ft, r_rt, disp_mm, force, fd[:n])
        out: Output = self.controller.update(sample)
        if t_s >= self.duration_s or out.done:
            duties = (0,) * n
        else:
            # clipped to 0..PWM_MAX as int (an int already in range is kept as it is; a
            # tuple of such ints, as controllers give, as it is)
            duties = out.duties
            if type(duties) is not tuple or any_out_of_range(duties):
                duties = tuple([d if type(d) is int and 0 <= d <= PWM_MAX
                                else max(0, min(PWM_MAX, int(d))) for d in duties])
        flags = int(frame.flags)
        if self.interlocks is not None:
            self.interlocks.check(t_s, duties, r_ft, bool(flags & _PULSE), r_rt)
        self._last_cmd = duties
        refs = out.r_ref_ohm or (None,) * n
        states = out.states
        n_states = len(states)
        row: list[Any] = [t_s, frame.seq, frame.t_ms, flags]
        for k in range(n):
            d = fd[k]
            row.extend(cells[k])
            # the volts are duty_to_volts(d), written out
            row += (d, duties[k], SUPPLY_V * d / PWM_MAX, states[k] if k < n_states else "",
                    refs[k])  # fmt: skip
        row += (disp, disp_mm, load, force, out.ref_mm, out.state)
        n_extra = self._n_extra
        if n_extra:
            ex = tuple(out.extra)[:n_extra]
            row += [*ex, *([None] * (n_extra - len(ex)))]
        return _new_step(sample, out, duties, row)


_PULSE = int(Flags.PULSE)


def any_out_of_range(duties: tuple[Any, ...]) -> bool:
    """Whether a duty of ``duties`` is not an int in 0..PWM_MAX."""
    for d in duties:
        if type(d) is not int or not 0 <= d <= PWM_MAX:
            return True
    return False


# Sample(...) and Step(...), built faster (smarig.types.fast_new)
_new_sample = fast_new(Sample)
_new_step = fast_new(Step)
# FrameProcessor.step writes its rows in this column order
assert RowHead._fields == ("t_s", "seq", "device_ms", "flags")
assert WireCells._fields == ("c1", "c2", "c3", "v1", "v2", "v3", "r_raw_ohm", "r_ohm", "duty",
                             "duty_cmd", "volts", "state", "r_ref_ohm")
assert RowTail._fields == ("disp_counts", "disp_mm", "load_counts", "force_n", "ref_mm", "state")
