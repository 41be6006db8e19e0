"""Safety interlocks checked on every frame (configured in the recipe's ``interlocks``)."""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass
from typing import Any

from smarig.errors import DeviceError, InterlockTripped
from smarig.recipe.schema import InterlockCfg

_MOSTLY_BAD_LINES = 10  # more than half of this many lines bad trips bad_lines at once


@dataclass(slots=True)
class _WireWatch:
    full_since: float | None = None
    bad_r_since: float | None = None
    no_r_since: float | None = None


class Interlocks:
    """Per-frame checks; :meth:`check` raises :class:`InterlockTripped`.

    - ``max_full_power``: a wire commanded at or above ``full_power_duty`` for
      longer than ``max_full_power_s`` without a break.
    - ``resistance_range``: a measurable (finite) filtered resistance outside
      ``[r_min_ohm, r_max_ohm]`` for longer than ``r_out_of_range_s``: a broken
      wire, a loose tap or a short.
    - ``no_resistance``: no measurable resistance on a wire, in frames whose
      taps were read with the MOSFET on (``measured``), for longer than
      ``r_out_of_range_s``: no current flows where the recipe says the wire is
      (wrong channel, open circuit, a tap channel with nothing on it).
    - ``bad_lines`` (:meth:`check_lines`): more than ``max_bad_line_fraction``
      of the device's lines bad over the last ``bad_line_window`` lines, or more
      than half of them bad once 10 lines came (checked on every frame and on
      every empty poll, so lines that never make a frame still count).

    The device-silence interlock is the runner's (it needs the wall clock).
    """

    def __init__(self, cfg: InterlockCfg, wires: list[str]) -> None:
        self.cfg = cfg
        self.wires = wires
        self._w = [_WireWatch() for _ in wires]
        self._lines: collections.deque[tuple[int, int]] = collections.deque([(0, 0)])

    def check_lines(self, lines: int, bad_lines: int) -> None:
        """Trip when the share of bad lines over the recent window is too high.

        ``lines`` and ``bad_lines`` are the reader's running totals.
        """
        cfg = self.cfg
        hist = self._lines
        hist.append((lines, bad_lines))
        while len(hist) > 1 and lines - hist[1][0] >= cfg.bad_line_window:
            hist.popleft()
        n0, b0 = hist[0]
        n, b = lines - n0, bad_lines - b0
        mostly_bad = n >= _MOSTLY_BAD_LINES and 2 * b > n  # do not wait for a full window
        if mostly_bad or (n >= cfg.bad_line_window and b > cfg.max_bad_line_fraction * n):
            raise InterlockTripped(
                f"interlock bad_lines: {b} of the device's last {n} lines were bad "
                f"(limit interlocks.max_bad_line_fraction = {cfg.max_bad_line_fraction:g}): "
                "wrong protocol or baud rate, a noisy cable, or a sketch printing another format"
            )

    def check(
        self,
        t_s: float,
        duties_cmd: tuple[int, ...],
        r_ohm: tuple[float, ...],
        measured: bool = False,
        r_raw: tuple[float, ...] | None = None,
    ) -> None:
        cfg = self.cfg
        full_duty, r_lo, r_hi = cfg.full_power_duty, cfg.r_min_ohm, cfg.r_max_ohm
        raw = r_raw if measured else None
        for k, w in enumerate(self._w):
            if raw is not None:
                if math.isfinite(raw[k]):
                    w.no_r_since = None
                elif w.no_r_since is None:
                    w.no_r_since = t_s
                elif t_s - w.no_r_since > cfg.r_out_of_range_s:
                    raise InterlockTripped(
                        f"interlock no_resistance: no current measured in {self.wires[k]} for "
                        f"{t_s - w.no_r_since:.1f} s although its taps were read with the MOSFET "
                        "on: check that the wire is on the channel the recipe names "
                        "(rig.channels), its taps and its supply"
                    )
            if duties_cmd[k] >= full_duty:
                if w.full_since is None:
                    w.full_since = t_s
                elif t_s - w.full_since > cfg.max_full_power_s:
                    raise InterlockTripped(
                        f"interlock max_full_power: {self.wires[k]} heated at duty >= "
                        f"{cfg.full_power_duty} for {t_s - w.full_since:.1f} s "
                        f"(limit interlocks.max_full_power_s = {cfg.max_full_power_s:g} s)"
                    )
            else:
                w.full_since = None
            r = r_ohm[k]
            if math.isfinite(r) and not r_lo <= r <= r_hi:
                if w.bad_r_since is None:
                    w.bad_r_since = t_s
                elif t_s - w.bad_r_since > cfg.r_out_of_range_s:
                    raise InterlockTripped(
                        f"interlock resistance_range: {self.wires[k]} resistance {r:.3f} ohm "
                        f"outside {cfg.r_min_ohm:g}..{cfg.r_max_ohm:g} ohm for "
                        f"{t_s - w.bad_r_since:.1f} s: check the wire, its taps and the shunt"
                    )
            else:
                w.bad_r_since = None


# ---------------------------------------------------------------- device clock

#: Per ``seq`` step the device clock must advance between these, ms: half the
#: shortest sample period (100 Hz) and twice the longest (10 Hz).
CLOCK_STEP_MS = (5.0, 200.0)
#: On a port paced by the wall clock, the device clock may run ahead of the wall
#: clock by at most this (s) plus ``CLOCK_LEAD_FRACTION`` of the elapsed time.
CLOCK_LEAD_S = 1.0
CLOCK_LEAD_FRACTION = 0.05
_WRAP = 2**32
_HALF_WRAP = _WRAP // 2
_STEP_LO, _STEP_HI = CLOCK_STEP_MS


class DeviceClock:
    """Unwraps ``t_ms`` (32 bits, wraps after 49.7 days) and checks it, frame by frame.

    - ``t_ms`` must never go back (after unwrapping: a step of more than half
      the 32-bit range is "back");
    - per ``seq`` step it must advance between :data:`CLOCK_STEP_MS`: a frozen
      clock (frames still counting) or a jump is a fault;
    - on a port paced by the wall clock (a real board), the device clock may not
      run ahead of the wall clock by more than :data:`CLOCK_LEAD_S` +
      :data:`CLOCK_LEAD_FRACTION` of the elapsed time (lagging is allowed:
      frames queued during a host stall arrive late).

    A frozen clock with a frozen ``seq`` is caught by the silence interlock,
    which counts only frames whose device time advanced.

    :meth:`update` returns the device time since the first frame, s, or raises
    :class:`~smarig.errors.DeviceError`.
    """

    def __init__(self, url: str, realtime: bool, check_steps: bool = True) -> None:
        self.url = url
        self.realtime = realtime
        self.check_steps = check_steps
        self._raw: int | None = None
        self._ms = 0  # unwrapped
        self._ms0 = 0
        self._seq = 0
        self._wall0 = 0.0
        self.advanced = False  # whether the last update moved the clock forward

    def update(self, seq: int, t_ms: int, wall_s: float) -> float:
        if self._raw is None:
            self._raw, self._ms, self._ms0, self._seq, self._wall0 = t_ms, t_ms, t_ms, seq, wall_s
            self.advanced = True
            return 0.0
        step = (t_ms - self._raw) % _WRAP
        if step >= _HALF_WRAP:
            raise DeviceError(
                f"{self.url}: device clock went back {_WRAP - step} ms (t_ms {self._raw} -> "
                f"{t_ms}) without a reset: the board's clock is faulty; heaters off"
            )
        dseq = seq - self._seq
        if self.check_steps and dseq > 0:
            per = step / dseq
            if not _STEP_LO <= per <= _STEP_HI:
                lo, hi = CLOCK_STEP_MS
                what = "frozen" if step == 0 else ("stalled" if per < lo else "jumped")
                raise DeviceError(
                    f"{self.url}: device clock {what}: t_ms advanced {step} ms over {dseq} "
                    f"frame(s) (seq {self._seq} -> {seq}), expected {lo:g}..{hi:g} ms per "
                    "frame: every timer of the run (duration, heating, interlocks) runs on "
                    "this clock, so the run stops with the heaters off"
                )
        self._raw = t_ms
        self._ms = ms = self._ms + step
        self._seq = seq
        self.advanced = step > 0
        t_s = (ms - self._ms0) / 1000.0
        if self.realtime:
            wall = wall_s - self._wall0
            if t_s - wall > CLOCK_LEAD_S + CLOCK_LEAD_FRACTION * wall:
                raise DeviceError(
                    f"{self.url}: device clock ran {t_s - wall:.1f} s ahead of the wall clock "
                    f"({t_s:.1f} s device, {wall:.1f} s wall; limit {CLOCK_LEAD_S:g} s + "
                    f"{CLOCK_LEAD_FRACTION:.0%}): heaters off"
                )
        return t_s


# ---------------------------------------------------------------- heat budget


def heat_limits(recipe: Any) -> list[Any]:
    """The heat budget of each wire of ``recipe`` (None where ``heat_budget.disable``).

    Wire constants come from the wire's ``preset`` (``sma1``, ``sma2``, ``ch6``
    or ``file:PATH`` of an identified wire); a wire without one gets the
    generic 0.5 mm x 140 mm NiTi wire of :class:`smarig.plant.WireParams`,
    whose estimate leaves the latent heat out (its transformation temperatures
    are not known; see :mod:`smarig.control.heat_budget`).
    The circuit: ``heat_budget.supply_v``, the wire's ``r_shunt_ohm``, the
    MOSFET and series resistance of the bench (:class:`smarig.plant.RigParams`),
    and the measurement pulse's on-time at the recipe's sample rate.
    """
    from smarig.control.heat_budget import Circuit, budget_for
    from smarig.errors import PlantError, RecipeError
    from smarig.plant.params import PRESETS, RigParams, WireParams, preset

    rig = recipe.rig
    bench = RigParams()
    pulse = 1100e-6 * rig.sample_rate_hz if rig.pulse else 0.0
    out: list[Any] = []
    for w in rig.wires:
        hb = w.heat_budget or rig.heat_budget
        if hb.disable:
            out.append(None)
            continue
        name = w.preset or (w.name if w.name in PRESETS else None)
        try:
            params = preset(name) if name else WireParams(name=w.name)
        except PlantError as exc:
            raise RecipeError(f"rig.wires {w.name}: preset: {exc}") from None
        amb = hb.ambient_c if hb.ambient_c is not None else rig.ambient_c
        circuit = Circuit(hb.supply_v, w.r_shunt_ohm, bench.r_ds_on_ohm, bench.r_series_ohm, pulse)
        try:
            # the latent heat counts only on a wire whose temperatures are known
            out.append(budget_for(params, circuit, hb.max_temp_c, amb, latent=bool(name)))
        except ValueError as exc:
            raise RecipeError(f"rig.wires {w.name}: {exc}") from None
    return out


#: Longest schedule simulated for the validation estimate, s.
_ESTIMATE_MAX_S = 4 * 3600.0


def heat_warnings(loaded: Any) -> list[str]:
    """``smarig validate`` / ``smarig run`` warnings from the heat budget.

    Open-loop modes (``binary``, ``profile``) have a duty schedule known in
    advance: it is replayed through each wire's budget and a wire whose
    estimated peak passes its limit is named, with the peak and when the run
    would be stopped. Closed-loop modes depend on the wire's response; their
    budget is enforced during the run only. A disabled budget is always warned.
    """
    from smarig.control import Sample
    from smarig.control.heat_budget import DEFAULT_MAX_TEMP_C, estimate_peak
    from smarig.runner.modes import build_controller

    recipe = loaded.recipe
    names = recipe.wire_names()
    limits = heat_limits(recipe)
    out = [f"rig.wires {names[k]}: heat_budget.disable is true: nothing limits how hot this "
           "wire gets (a run logs it in events.csv and summary.json)"
           for k, lim in enumerate(limits) if lim is None]
    out += [f"rig.wires {names[k]}: heat_budget.max_temp_c is {lim.max_temp_c:g} °C, above the "
            f"default {DEFAULT_MAX_TEMP_C:g} °C: make sure this wire can take it"
            for k, lim in enumerate(limits) if lim is not None and lim.max_temp_c > DEFAULT_MAX_TEMP_C]
    if loaded.mode not in ("binary", "profile") or all(lim is None for lim in limits):
        return out
    ctrl = build_controller(loaded)
    dt = 1.0 / recipe.rig.sample_rate_hz
    t_end = min(recipe.duration_s, _ESTIMATE_MAX_S)
    n = len(names)
    sched: list[tuple[int, ...]] = []
    nan = float("nan")
    for i in range(int(t_end / dt) + 1):
        o = ctrl.update(Sample(i * dt, (nan,) * n, (nan,) * n, 0.0, 0.0, (0,) * n))
        sched.append(tuple(int(d) for d in o.duties))
        if o.done:
            break
    for k, lim in enumerate(limits):
        if lim is None:
            continue
        col = [d[k] for d in sched]

        def duty_at(t: float, col: list[int] = col) -> float:
            return float(col[min(int(t / dt), len(col) - 1)])

        peak, t_peak, trip = estimate_peak(lim, duty_at, len(sched) * dt, dt)
        if trip is not None:
            out.append(
                f"rig.wires {names[k]}: the recipe heats this wire past its heat budget: "
                f"estimated peak {peak:.0f} °C at t = {t_peak:.1f} s, limit "
                f"{lim.max_temp_c:g} °C (heat_budget.max_temp_c); the run would stop with the "
                f"heaters off at about t = {trip:.1f} s. At full power the budget allows "
                f"{lim.max_full_s:.1f} s from cold"
            )
    return out
