"""Pure controllers of the commissioning runs (one sample in, one output out).

- :class:`CoolToFlatTail` wraps a binary pulse and ends the run once the heated
  wire has cooled back to a flat displacement tail.
- :class:`HoldScan` heats one wire, catches it at R_ms with the PRFC's balance
  hold (:class:`smarig.control.hold.BalanceHold`), then lowers a constant hold
  duty step by step until the wire creeps down its front, and reads the balance
  duty off the creep speeds (:class:`ScanRules`; docs/operating.md, "Commissioning").
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from smarig.analysis.identify import heating_corners
from smarig.control import Output, Sample
from smarig.control.base import volts_to_duty
from smarig.control.hold import BalanceHold, HoldPhase
from smarig.control.pi import PIGains
from smarig.control.prfc import HEAT_TURN_TAU_S
from smarig.errors import AnalysisError
from smarig.signal.filters import TimedEMA
from smarig.types import PWM_MAX, SUPPLY_V


@dataclass(frozen=True)
class TailRules:
    """When a cooling wire counts as back at its flat tail.

    The displacement must have stayed within ``flat_mm`` over the last ``flat_s``
    and have fallen back below ``recovered`` of the pulse's peak over the
    pre-heating level (or the pulse moved less than ``min_stroke_mm``), at least
    ``min_cool_s`` after heating off. ``max_cool_s`` after heating off the run
    ends anyway, in state ``cool_timeout``.

    Before heating, the rig must be at rest: the heating starts at its planned time only
    if the displacement's least-squares drift over the last ``idle_s`` is within
    ``idle_mm`` (a wire still returning from an earlier run, this wire's or another's on
    the same sensor, would spoil the pre-heating level the stroke and ``R_mf`` are read
    against); otherwise it waits for that, at most ``max_cool_s``, then the run ends in
    state ``not_idle``.
    """

    min_cool_s: float = 5.0
    flat_s: float = 5.0
    flat_mm: float = 0.01
    recovered: float = 0.05
    min_stroke_mm: float = 0.02
    max_cool_s: float = 150.0
    idle_s: float = 3.0
    idle_mm: float = 0.01


class _Rest:
    """Whether the displacement is at rest before heating (:class:`TailRules` ``idle_s``,
    ``idle_mm``): its least-squares drift over the last ``idle_s``."""

    def __init__(self, rules: TailRules) -> None:
        self.rules = rules
        self.window: deque[tuple[float, float]] = deque()

    def add(self, t: float, d: float) -> None:
        self.window.append((t, d))
        while self.window and self.window[0][0] < t - self.rules.idle_s:
            self.window.popleft()

    def drift_mm(self) -> float:
        """The drift over the window (slope times ``idle_s``), mm; inf on too few samples."""
        pts = self.window
        if len(pts) < 5 or pts[-1][0] - pts[0][0] < 0.9 * self.rules.idle_s:
            return math.inf
        n = len(pts)
        mt = sum(p[0] for p in pts) / n
        md = sum(p[1] for p in pts) / n
        var = sum((p[0] - mt) ** 2 for p in pts)
        cov = sum((p[0] - mt) * (p[1] - md) for p in pts)
        return abs(cov / var) * self.rules.idle_s if var > 0 else math.inf

    def at_rest(self) -> bool:
        return self.drift_mm() <= self.rules.idle_mm


class _Tail:
    """Tracks the displacement after heating off (shared by both controllers)."""

    def __init__(self, rules: TailRules) -> None:
        self.rules = rules
        self.window: deque[tuple[float, float]] = deque()
        self.base = math.nan
        self.peak = -math.inf
        self._pre: list[float] = []

    def pre(self, d: float) -> None:
        self._pre.append(d)
        self._pre = self._pre[-60:]

    def start(self) -> None:
        self.base = sum(self._pre) / len(self._pre) if self._pre else 0.0

    def update(self, t: float, d: float, t_off: float) -> str:
        """'' while cooling, 'cooled' at the flat tail, 'cool_timeout' after max_cool_s."""
        r = self.rules
        self.peak = max(self.peak, d)
        self.window.append((t, d))
        while self.window and self.window[0][0] < t - r.flat_s:
            self.window.popleft()
        if t - t_off < r.min_cool_s:
            return ""
        vals = [v for _, v in self.window]
        span = self.window[-1][0] - self.window[0][0] if self.window else 0.0
        stroke = self.peak - self.base
        back = stroke < r.min_stroke_mm or d - self.base <= r.recovered * stroke
        if span >= 0.95 * r.flat_s and max(vals) - min(vals) <= r.flat_mm and back:
            return "cooled"
        if t - t_off >= r.max_cool_s:
            return "cool_timeout"
        return ""


class CoolToFlatTail:
    """A binary pulse controller that ends the run at the heated wire's flat tail.

    Parameters
    ----------
    inner : controller
        The binary controller (one heated wire).
    wire : int
        Index of the heated wire.
    heat_off_s : float, s
        End of its heating pulse.
    rules : TailRules
    replan : callable or None
        ``replan(heat_start_s)``: the inner controller with its pulse starting at
        ``heat_start_s`` (same length). Given, the heating waits for the rig to be at rest
        (:class:`TailRules` ``idle_s``, ``idle_mm``); None: it starts when ``inner`` says.
    heat_start_s : float, s
        When ``inner``'s pulse starts (with ``replan``).
    """

    def __init__(self, inner, wire: int, heat_off_s: float, rules: TailRules = TailRules(),
                 replan=None, heat_start_s: float = math.nan) -> None:
        self.inner = inner
        self.n_wires = inner.n_wires
        self.k = wire
        self.heat_off_s = heat_off_s
        self.tail = _Tail(rules)
        self.rest = _Rest(rules)
        self.replan = replan
        self.heat_start_s = heat_start_s
        self._planned_s = heat_start_s
        self._events: list[dict] = []
        self._started = False
        self.end = ""

    def _gate(self, t: float, d: float) -> str:
        """Before heating: postpone the pulse by a sample while the rig is not at rest;
        'not_idle' once it has waited ``max_cool_s``."""
        self.rest.add(t, d)
        if self.replan is None or self._started or t < self.heat_start_s - 1e-9:
            return ""
        if self.rest.at_rest():
            return ""
        if t - self._planned_s >= self.tail.rules.max_cool_s:
            return "not_idle"
        # not this sample: from the next one on at the earliest (the same pulse length)
        start = t + 1e-6
        self.heat_off_s += start - self.heat_start_s
        self.heat_start_s = start
        self.inner = self.replan(start)
        return ""

    def update(self, sample: Sample) -> Output:
        t, d = sample.t_s, sample.disp_mm
        if not self._started and self._gate(t, d) and not self.end:
            self.end = "not_idle"
            self._events.append({"wire": self.k, "kind": "not_idle", "t_s": t,
                                 "detail": f"the displacement drifted {self.rest.drift_mm():.4f} mm "
                                           f"over {self.rest.rules.idle_s:g} s before heating"})
        if self.end == "not_idle":
            return Output(duties=(0,) * self.n_wires, states=("off",) * self.n_wires,
                          state=self.end, r_ref_ohm=(None,) * self.n_wires, done=True)
        out = self.inner.update(sample)
        if t < self.heat_off_s - 1e-9:
            if not any(out.duties):
                self.tail.pre(d)
            elif not self._started:
                self._started = True
                self.tail.start()
            self.tail.peak = max(self.tail.peak, d)
            return out
        why = self.tail.update(t, d, self.heat_off_s)
        if why and not self.end:
            self.end = why
            self._events.append({"wire": self.k, "kind": why, "t_s": t,
                                 "detail": f"peak {self.tail.peak - self.tail.base:.4f} mm "
                                           f"over the pre-heating level"})
        if self.end:
            return Output(duties=(0,) * self.n_wires, states=out.states, state=self.end,
                          r_ref_ohm=out.r_ref_ohm, done=True)
        return out

    def events(self) -> list[dict]:
        return self.inner.events() + self._events


@dataclass(frozen=True)
class ScanRules:
    """The hold scan of :class:`HoldScan` (docs/operating.md, "Commissioning").

    After the catch (``learn_s``, PRFC's catch, which learns the balance duty too
    high: its positive feedback off the front inflates the mean) the hold duty
    starts at the catch's balance and is multiplied by ``down`` every ``step_s``
    (the first step, which still carries the catch's settling, never counts as
    creeping). A step *creeps* when the displacement's least-squares slope over its last
    ``fit_s`` falls below ``-creep_um_s``: the wire has cooled onto its front and
    transforms back. On the front the wire's temperature is pinned, so the heat
    balance makes the creep speed proportional to how far the duty lies below the
    balance duty, with no thermal lag. The first creeping step reached the front
    part way through (thermal lag), so its duty is repeated for one more step,
    then lowered once more: the balance duty is where the straight line through
    those two steps' (duty, creep speed) points reaches zero speed (clamped
    between the lower duty and the catch's balance; with ``floor_at_held``, never
    below the lowest duty at which a step held: that step held the wire higher up its
    front, nearer where PRFC holds it).
    """

    start_s: float = 5.0
    learn_s: float = 10.0
    step_s: float = 8.0
    fit_s: float = 4.0
    down: float = 0.88
    creep_um_s: float = 0.25
    creep_steps: int = 2
    min_duty: float = 1.0
    max_duty: float = 60.0
    hysteresis_ohm: float = 0.002
    settle_timeout_s: float = 40.0
    detect_tau_s: float = 1.0
    floor_at_held: bool = False


@dataclass(frozen=True)
class CheckRules:
    """The hold check of :class:`HoldScan` after its scan (docs/operating.md, "Commissioning").

    The scan reads its balance duty a few hundredths of a mm down the wire's front,
    where the wire balances at a lower duty than at the top of the front where PRFC
    holds it. So the duty is checked the way PRFC uses it: the wire is brought back to
    a fully contracted state (re-heated at full voltage until its displacement's
    ``top_mean_s`` mean is back within ``top_fraction`` of its stroke, at least
    ``top_mm``, of the top its first heating reached, or for at most
    ``reheat_fraction`` of ``heat_s``; with ``recool``: cooled to its flat tail and
    heated again as at first), settles, and is held from the turn of its resistance
    by PRFC's balance hold started warm at the duty (a constant ``keep_factor`` times
    it, as ``hold.first_duty_per_wire``) for ``hold_s``. If the
    range of the displacement's mean over ``mean_s`` since the hold started exceeds
    ``max_drift_mm`` (half PRFC's 60 s hold floor; the try stops as soon as it does),
    the duty is raised
    by ``raise_fraction`` and checked again, at most ``max_tries`` tries in all.
    A try also ends, as drifted, once ``early_s`` or more into its hold its drift so far
    plus its creep speed over the last ``early_s`` (least squares) carried on to
    ``hold_s`` exceeds ``early_factor`` times ``max_drift_mm`` (0: never early).
    ``max_tries = 0`` skips the check (the scan's duty is used as it is).

    A try that drifted out need not be followed by the next rung up when it plainly fell
    short by more: the scan measured how fast the wire creeps per count below its balance
    (its creep speed line, ``k`` um/s per count), so a try that crept at ``v`` um/s (its
    drift over the seconds it held, or its least-squares speed when it ended early) lies
    about ``v / k`` counts short. The next try is raised by as many rungs of
    ``raise_fraction`` as that shortfall needs, at most ``1 + skip_rungs`` (the estimate is
    rough: a try's first seconds carry its settling). The tries stay on the same rungs
    (the scan's estimate times ``(1 + raise_fraction) ** n``, n < ``max_tries``), so a
    skip only leaves out a rung the shortfall says would drift too; ``skip_rungs = 0``
    raises one rung at a time.

    With ``warm_full_hold`` (the default), when two tries in a row ended early and the
    higher duty crept at least as fast as the lower, the drift is not the front's: more
    heat only warms the held wire, whose austenite lengthens (about 2 um/K) while its
    temperature settles over tens of seconds, and the early end's straight-line
    extrapolation of that settling reads as creep. The least-creeping try's duty is then
    held once more for the whole ``hold_s``, without the early end: it is the hold duty
    if it stays within ``max_drift_mm``, and the check fails if it does not (raising the
    duty further would only warm the wire more).
    """

    hold_s: float = 60.0
    mean_s: float = 1.0
    max_drift_mm: float = 0.015
    raise_fraction: float = 0.05
    max_tries: int = 6
    keep_factor: float = 1.02
    recool: bool = False
    top_mean_s: float = 0.5
    top_fraction: float = 0.01
    top_mm: float = 0.005
    reheat_fraction: float = 0.5
    early_s: float = 10.0
    early_factor: float = 3.0
    skip_rungs: int = 2
    warm_full_hold: bool = True


def rungs_up(duty: float, speed_um_s: float, k_um_s_count: float, raise_fraction: float,
             skip_rungs: int) -> int:
    """How many rungs of ``raise_fraction`` the next check try goes up after a try at
    ``duty`` that crept at ``speed_um_s``, on a wire whose creep speed grows by
    ``k_um_s_count`` per count below its balance (the scan's line): the rungs the
    shortfall ``speed / k`` needs, between 1 and ``1 + skip_rungs`` (1 when the scan gave
    no line or the try did not creep)."""
    if not (skip_rungs > 0 and duty > 0 and math.isfinite(speed_um_s) and speed_um_s > 0
            and math.isfinite(k_um_s_count) and k_um_s_count > 0):
        return 1
    need = math.log1p(speed_um_s / k_um_s_count / duty) / math.log1p(raise_fraction)
    return max(1, min(1 + skip_rungs, math.ceil(need - 1e-9)))


class HoldScan:
    """Heat one wire, catch it at R_ms, then find its balance duty (:class:`ScanRules`).

    States of the scanned wire: ``wait``, ``heating``, ``settling``, ``catch``,
    ``scan``, then per check try (:class:`CheckRules`) ``reheat`` (``recool`` and
    ``heating`` with ``recool``), ``settling``, ``check``, and finally ``cooling`` (to the
    flat tail; with ``cool_after=False`` the run ends at the release, heaters off, when
    nothing follows it); the overall state ends ``scanned`` (a duty was
    found and, with the check, held), ``failed`` (no catch, the wire crept at every
    duty, or no try held it) or ``cool_timeout``.
    Results: :attr:`held_duty` (the duty that held, counts), :attr:`scan_duty` (the
    scan's own estimate), :attr:`catch_duty` (the catch's learned balance),
    :attr:`steps` (duty, start, end, displacement slope in um/s, held),
    :attr:`tries` (duty, drift mm, seconds held, held).
    """

    def __init__(self, n_wires: int, wire: int, *, r_as: float, r_af: float, r_ms: float,
                 heat_s: float, volts: float = SUPPLY_V, gains: PIGains | None = None,
                 ramp_ohm_s: float = 1e-3, rules: ScanRules = ScanRules(),
                 tail: TailRules = TailRules(), check: CheckRules = CheckRules(max_tries=0),
                 pulse_s: float | None = None,
                 continue_stroke_mm: tuple[float, float] | None = None,
                 continue_if_short_mm: tuple[float, float] | None = None,
                 cutoff_hz: float = 2.0, cool_after: bool = True) -> None:
        self.n_wires = n_wires
        # after the release, cool to the flat tail (the next run needs the rig idle); False:
        # the run ends at the release, heaters off (nothing is measured after it)
        self.cool_after = cool_after
        # a ladder pulse that may run on into the scan: a binary pulse of pulse_s, then,
        # at the turn of R, the scan if the stroke lies within continue_stroke_mm, or
        # within continue_if_short_mm and identify's heating test refuses the pulse as a
        # major loop (its resistance, low-passed at cutoff_hz as identify does)
        self.pulse_s = pulse_s
        self.continue_stroke_mm = continue_stroke_mm
        self.continue_if_short_mm = continue_if_short_mm
        self.cutoff_hz = cutoff_hz
        self._rec: list[tuple[float, float]] = []  # (t, raw R) of the ladder pulse
        self.t_heat_off = math.nan
        self._heat_on_s = math.nan
        self.k = wire
        self.r_as, self.r_af, self.r_ms = r_as, r_af, r_ms
        self.heat_s = heat_s
        self.heat_duty = volts_to_duty(volts)
        self.rules = rules
        self.gains = gains or PIGains(4000.0, 200.0)
        self.ramp_ohm_s = ramp_ohm_s
        self.hold = BalanceHold(self.gains, rules.max_duty, rules.learn_s, 1.0, ramp_ohm_s)
        self.check = check
        self.scan_duty = math.nan
        self.creep_k = math.nan  # the scan's creep speed per count below the balance, um/s
        self._rung = 0  # the try's rung: scan_duty * (1 + raise_fraction) ** rung
        self._creep_now = math.nan  # the last early-ended try's creep speed, um/s
        self.tries: list[tuple[float, float, float, bool]] = []
        # (duty, creep speed um/s) of the tries that ended early, and whether the current
        # try is the full hold of a warming wire (CheckRules.warm_full_hold)
        self._early: list[tuple[float, float]] = []
        self._full_hold = False
        self._try_duty = math.nan
        self._d_lo = math.inf
        self._d_hi = -math.inf
        self._d_win: deque[tuple[float, float]] = deque()
        self._recool = _Tail(tail)
        self.tail = _Tail(tail)
        self._rest = _Rest(tail)
        self._d_top: deque[tuple[float, float]] = deque()
        self._d_all: deque[tuple[float, float]] = deque()
        self._top = -math.inf  # the highest mean displacement before the scan, mm
        self.state = "wait"
        self.since = 0.0
        self.duty = 0.0
        self._acc = 0.0  # dither error
        self.heat_r = TimedEMA(HEAT_TURN_TAU_S)  # heating: R for the peak and the R_af test, as PRFC
        self.settle_r = TimedEMA(rules.detect_tau_s)  # settling: R for the turn-up
        self.peak = -math.inf
        self.low = math.inf
        self.recent: deque[tuple[float, float]] = deque()
        self.steps: list[tuple[float, float, float, float, bool]] = []
        self.catch_duty = math.nan
        self.held_duty = math.nan
        self.t_off = math.nan
        self.result = ""
        self._events: list[dict] = []

    # ---------------------------------------------------------------- helpers
    def _event(self, kind: str, t: float, detail: str = "") -> None:
        self._events.append({"wire": self.k, "kind": kind, "t_s": t, "detail": detail})

    def _set(self, state: str, t: float) -> None:
        self.state, self.since = state, t

    @staticmethod
    def _smooth(ema: TimedEMA, r: float, t: float) -> float:
        """``ema`` updated with ``r`` when it is finite; its value either way."""
        return ema.update(r, t) if math.isfinite(r) else ema.value

    def _pulse_only(self) -> bool:
        """The first heating was a ladder pulse that has not yet run on into the scan."""
        return (self.pulse_s is not None and not self.steps and not self.tries
                and not any(e["kind"] == "continue" for e in self._events))

    def _run_on(self) -> str:
        """Why the ladder pulse runs on into the scan at its turn ('' if it does not)."""
        stroke = self.tail.peak - self.tail.base
        lo, hi = self.continue_stroke_mm or (math.inf, -math.inf)
        if lo <= stroke <= hi:
            return (f"stroke {stroke:.4f} mm (within {lo:.4f} .. {hi:.4f} mm: the ladder is "
                    "done): on into the scan")
        lo, hi = self.continue_if_short_mm or (math.inf, -math.inf)
        if not lo <= stroke <= hi:
            return ""
        ts = np.array([p[0] for p in self._rec])
        rs = np.array([p[1] for p in self._rec])
        t_on = self._heat_on_s
        try:
            heating_corners(ts, rs, t_on, t_on + float(self.pulse_s or 0.0), cutoff_hz=self.cutoff_hz)
        except AnalysisError as exc:
            return (f"stroke {stroke:.4f} mm (within {lo:.4f} .. {hi:.4f} mm, where the ladder "
                    f"is done unless this pulse is a major loop), and identify refuses it: {exc}; "
                    "on into the scan")
        return ""

    def _just_a_pulse(self) -> None:
        """The ladder pulse's stroke says the ladder goes on: the run stays a plain binary
        pulse and ends at the flat tail (no hold, no release event)."""
        self.duty = 0.0
        self.result = "cooled"
        self.t_off = self.t_heat_off
        self.pulse_s = None
        self._set("cooling", self.t_heat_off)

    def _off(self, t: float, why: str, result: str) -> None:
        self.duty = 0.0
        self.result = result
        self.t_off = t
        self._set("cooling", t)
        self._event("release", t, why)

    def _slope_um_s(self, t: float) -> float:
        pts = [(ts, d) for ts, d in self.recent if ts >= t - self.rules.fit_s]
        if len(pts) < 5:
            return 0.0
        n = len(pts)
        mt = sum(p[0] for p in pts) / n
        md = sum(p[1] for p in pts) / n
        var = sum((p[0] - mt) ** 2 for p in pts)
        cov = sum((p[0] - mt) * (p[1] - md) for p in pts)
        return 1e3 * cov / var if var > 0 else 0.0

    def _next_step(self, t: float) -> None:
        d = self.duty
        slope = self._slope_um_s(t)
        # the first step, at the catch's own duty, still carries the catch's settling: it
        # never counts as creeping (the catch's duty is above the balance, docstring)
        held = slope > -self.rules.creep_um_s or not self.steps
        self.steps.append((d, self.since, t, slope, held))
        self._event("scan_step", t, f"duty {d:.2f}: {'held' if held else 'crept'} "
                                    f"({slope:+.2f} um/s)")
        creeping: list[tuple[float, float]] = []  # the trailing creeping steps
        for st in reversed(self.steps):
            if st[4]:
                break
            creeping.insert(0, (st[0], -st[3]))
        if len(creeping) >= 3:
            # the first creeping step crossed onto the front part way through (thermal
            # lag); its repeat at the same duty and the next one down are on the front
            # throughout: their speeds are the lag-free ones
            self._finish(t, creeping[1:])
            return
        nxt = d if len(creeping) == 1 else d * self.rules.down
        if nxt < self.rules.min_duty:
            self.held_duty = math.nan
            self._off(t, f"held down to {d:.2f} counts: no front found", "failed")
            return
        self.duty = nxt
        self._set("scan", t)

    def _finish(self, t: float, creeping: list[tuple[float, float]]) -> None:
        top = max(self.catch_duty, creeping[0][0])
        lo = min(c[0] for c in creeping)
        held = [st[0] for st in self.steps[1:] if st[4]]
        if self.rules.floor_at_held and held:
            # the wire held at the last duty above its first creep, higher up its front
            lo = max(lo, min(held))
        n = len(creeping)
        md = sum(c[0] for c in creeping) / n
        mc = sum(c[1] for c in creeping) / n
        var = sum((c[0] - md) ** 2 for c in creeping)
        k = -sum((c[0] - md) * (c[1] - mc) for c in creeping) / var if var > 0 else 0.0
        if k > 0:
            self.creep_k = k
            est = md + mc / k  # zero creep speed on the line c = k (d* - d)
            how = f"creep speed {k:.2f} um/s per count"
        else:
            est = creeping[0][0] / self.rules.down
            how = "creep speed did not grow as the duty fell: the step above the first creep"
        self.scan_duty = min(max(est, lo), top)
        why = (f"balance duty {self.scan_duty:.2f} counts ({how}; crept at "
               f"{', '.join(f'{c[0]:.2f}' for c in creeping)})")
        if self.check.max_tries <= 0:
            self.held_duty = self.scan_duty
            self._off(t, why, "scanned")
            return
        self._event("scan_end", t, why)
        self._rung = 0
        self._reheat(t, self.scan_duty)

    # ---------------------------------------------------------------- check
    def _reheat(self, t: float, duty: float) -> None:
        """Start a check try at ``duty``.

        With ``check.recool`` the wire cools to its flat tail (martensite), then is heated
        as at first. Otherwise (the default) it is re-heated at full voltage from where
        it stands, a little down its front, until its displacement is back at the top
        of its stroke (:meth:`_top_reached`), so that the try starts, like PRFC's first
        hold, from a fully contracted wire cooling onto its front.
        """
        self._try_duty = min(duty, self.rules.max_duty)
        if self.check.recool:
            self.duty = 0.0
            self._recool = _Tail(self.tail.rules)
            self._recool.base = self.tail.base
            self._set("recool", t)
            return
        self._heat_again(t)
        self._set("reheat", t)

    def _heat_again(self, t: float) -> None:
        self.duty = float(self.heat_duty)
        self.heat_r.reset()
        self.peak = -math.inf
        self._set("heating", t)
        how = "" if self.check.recool else (
            f", re-heated to the top of its stroke ({self._top - self.tail.base:.3f} mm)")
        self._event("heat_on", t, f"hold check {len(self.tries) + 1} of at most "
                                  f"{self.check.max_tries}: duty {self._try_duty:.2f} counts{how}")

    def _mean_disp(self, t: float, d: float) -> float:
        """The displacement's mean over the last ``check.top_mean_s``, mm."""
        self._d_top.append((t, d))
        while self._d_top[0][0] <= t - self.check.top_mean_s:
            self._d_top.popleft()
        return sum(v for _, v in self._d_top) / len(self._d_top)

    def _top_reached(self, t: float, m: float) -> str:
        """'' while re-heating, else why the re-heat ends: the mean displacement is back
        within ``check.top_fraction`` of the stroke (at least ``check.top_mm``) of the top
        the first heating reached, or ``check.reheat_fraction`` of the heating time has
        passed (a wire that does not come back up: the try goes on from there)."""
        c = self.check
        stroke = self._top - self.tail.base
        tol = max(c.top_mm, c.top_fraction * stroke)
        if m >= self._top - tol:
            return (f"back at the top of its stroke: {m - self.tail.base:.3f} of "
                    f"{stroke:.3f} mm after {t - self.since:.2f} s")
        if t - self.since >= c.reheat_fraction * self.heat_s:
            return (f"re-heat cut at {c.reheat_fraction:g} x the heating time "
                    f"({t - self.since:.2f} s): {m - self.tail.base:.3f} of {stroke:.3f} mm")
        return ""

    def _heading_mm(self, t: float, drift: float) -> str:
        """'' unless the try is plainly creeping out: after ``check.early_s`` of hold, its
        drift so far plus the creep speed of the last ``early_s`` (least squares over the
        raw displacement) carried on to the end of the hold exceeds ``check.early_factor``
        times the limit. Then the try ends there (its drift would pass the limit later)."""
        c = self.check
        held = t - self.since
        if c.early_factor <= 0 or held < c.early_s or held >= c.hold_s or self._full_hold:
            return ""
        pts = [(ts, v) for ts, v in self._d_all if ts >= t - c.early_s]
        if len(pts) < 10:
            return ""
        n = len(pts)
        mt = sum(p[0] for p in pts) / n
        mv = sum(p[1] for p in pts) / n
        var = sum((p[0] - mt) ** 2 for p in pts)
        slope = sum((p[0] - mt) * (p[1] - mv) for p in pts) / var if var > 0 else 0.0
        ahead = drift + max(0.0, -slope) * (c.hold_s - held)
        if ahead <= c.early_factor * c.max_drift_mm:
            return ""
        self._creep_now = -1e3 * slope
        return (f"; creeping {-1e3 * slope:.2f} um/s over the last {c.early_s:g} s: "
                f"{ahead:.3f} mm by {c.hold_s:g} s")

    def _try_end(self, t: float, drift: float, heading: str = "") -> None:
        c = self.check
        held_s = t - self.since
        ok = drift <= c.max_drift_mm + 1e-9 and not heading
        self.tries.append((self._try_duty, drift, held_s, ok))
        up, skip = 1, ""
        if not ok:
            # how far short the try fell, on the scan's creep speed line (CheckRules)
            speed = self._creep_now if heading else 1e3 * drift / max(held_s, c.mean_s)
            up = rungs_up(self._try_duty, speed, self.creep_k, c.raise_fraction, c.skip_rungs)
            up = min(up, max(1, c.max_tries - 1 - self._rung))
            if up > 1:
                skip = (f"; {speed:.2f} um/s at {self.creep_k:.2f} um/s per count is "
                        f"{speed / self.creep_k:.2f} counts short: next try {up} rungs up")
        self._event("hold_check", t, f"duty {self._try_duty:.2f}: {'held' if ok else 'drifted'} "
                                     f"{drift:.4f} mm in {held_s:.0f} s{heading} (limit "
                                     f"{c.max_drift_mm:g} mm over {c.hold_s:g} s){skip}")
        if ok:
            self.held_duty = self._try_duty
            tried = ", ".join(f"{d:.2f} {dr:.3f} mm" for d, dr, _, _ in self.tries)
            self._off(t, f"hold duty {self.held_duty:.2f} counts (scan {self.scan_duty:.2f}; "
                         f"checked: {tried})", "scanned")
            return
        if heading:
            self._early.append((self._try_duty, self._creep_now))
        warm = self._warming()
        if warm and not self._full_hold and c.warm_full_hold:
            duty, why = warm
            self._full_hold = True
            self._event("hold_check", t, f"{why}: the drift is the wire warming, not its "
                                         f"front; duty {duty:.2f} held the full "
                                         f"{c.hold_s:g} s, without the early end")
            self._reheat(t, duty)
            return
        if self._full_hold:  # the warming wire's full hold drifted out too: no duty holds
            self.held_duty = math.nan
            self._off(t, f"no hold duty held the wire within {c.max_drift_mm:g} mm over "
                         f"{c.hold_s:g} s: more duty only warmed it, and the least-creeping "
                         f"duty {self._try_duty:.2f} counts drifted {drift:.4f} mm", "failed")
            return
        if len(self.tries) >= c.max_tries or self._rung + 1 >= c.max_tries:
            self.held_duty = math.nan
            self._off(t, f"no hold duty held the wire within {c.max_drift_mm:g} mm over "
                         f"{c.hold_s:g} s in {len(self.tries)} tries (last "
                         f"{self._try_duty:.2f} counts, drift {drift:.4f} mm)", "failed")
            return
        self._rung += up
        self._reheat(t, self._try_duty * (1.0 + c.raise_fraction) ** up)

    def _warming(self) -> tuple[float, str] | None:
        """(duty, why) when the last two tries ended early and the higher duty crept at
        least as fast: more heat did not slow the drift, so it is the wire warming
        (lengthening as austenite) rather than creeping down its front, and the early end's
        extrapolation of it is not a verdict. The duty is the least-creeping try's."""
        if len(self._early) < 2:
            return None
        (d0, v0), (d1, v1) = self._early[-2], self._early[-1]
        if not (d1 > d0 and v1 >= v0 and math.isfinite(v0) and math.isfinite(v1)):
            return None
        duty, v = min(self._early, key=lambda e: e[1])
        return duty, (f"duty {d1:.2f} crept {v1:.2f} um/s, no slower than {d0:.2f} at "
                      f"{v0:.2f} um/s")

    # ---------------------------------------------------------------- update
    def update(self, sample: Sample) -> Output:
        t, d = sample.t_s, sample.disp_mm
        r = sample.r_ohm[self.k]
        self.recent.append((t, d))
        while self.recent and self.recent[0][0] < t - self.rules.fit_s - 0.5:
            self.recent.popleft()
        st = self.state
        if self._pulse_only():
            self._rec.append((t, sample.r_raw_ohm[self.k]))
        m = self._mean_disp(t, d)
        if st in ("heating", "settling", "catch") and not self.steps:
            self._top = max(self._top, m)
        if st == "wait":
            self.tail.pre(d)
            self._rest.add(t, d)
            if t >= self.rules.start_s and not self._rest.at_rest():
                # the rig is not at rest yet (TailRules idle_s, idle_mm): wait for it
                if t - self.rules.start_s >= self.tail.rules.max_cool_s:
                    self._event("not_idle", t, f"the displacement drifted "
                                               f"{self._rest.drift_mm():.4f} mm over "
                                               f"{self._rest.rules.idle_s:g} s before heating")
                    return self._output("not_idle", True)
            elif t >= self.rules.start_s:
                self.tail.start()
                self.duty = float(self.heat_duty)
                self._set("heating", t)
                self._event("heat_on", t, "hold scan" if self.pulse_s is None else "")
                self._heat_on_s = t
        elif st == "recool":
            why = self._recool.update(t, d, self.since)
            if why == "cooled":
                self._heat_again(t)
            elif why:
                self._off(t, "the wire did not cool to a flat displacement before its hold "
                             "check", "failed")
        elif st == "reheat":
            why = self._top_reached(t, m)
            if why:
                self.duty = 0.0
                self._event("heat_off", t, why)
                self.settle_r.reset()
                self.low = math.inf
                self._set("settling", t)
        elif st == "heating":
            self.tail.peak = max(self.tail.peak, d)
            e = self._smooth(self.heat_r, r, t)
            self.peak = max(self.peak, e)
            armed = self.peak >= self.r_af + 0.5 * (self.r_as - self.r_af)
            why = ""
            if self._pulse_only():
                # the ladder pulse: exactly pulse_s at full voltage, as the pulse mode's
                if t - self.since >= float(self.pulse_s or 0.0) - 1e-9:
                    why = " "
            elif armed and math.isfinite(e) and e <= self.r_af:
                why = f"R_af reached: R {e:.4f} <= {self.r_af:.4f} ohm"
            elif t - self.since >= self.heat_s:
                why = f"heating time {self.heat_s:g} s"
            if why:
                self.duty = 0.0
                self._event("heat_off", t, why.strip())
                self.settle_r.reset()
                self.low = math.inf
                self.t_heat_off = t
                self._set("settling", t)
        elif st == "settling":
            self.tail.peak = max(self.tail.peak, d)
            e = self._smooth(self.settle_r, r, t)
            if math.isfinite(e):
                self.low = min(self.low, e)
            h = self.rules.hysteresis_ohm
            target = self.r_ms
            go = ""
            if math.isfinite(e) and e >= self.low + h and self.low < self.r_ms + h:
                target = max(self.r_ms, self.low + h) if self.low > self.r_ms - h else self.r_ms
                go = f"R turned up at {self.low:.4f} ohm: holding at {target:.4f} ohm"
            elif t - self.since >= self.rules.settle_timeout_s:
                if self._pulse_only():
                    self._just_a_pulse()
                    return self._output(self.state, False)
                self._off(t, f"no catch within {self.rules.settle_timeout_s:g} s of heating off "
                             f"(R {e:.4f}, R_ms {self.r_ms:.4f} ohm)", "failed")
            if go and self._pulse_only():
                why_on = self._run_on()
                if not why_on:
                    self._just_a_pulse()
                    return self._output(self.state, False)
                self._event("continue", t, why_on)
            if go and math.isfinite(self._try_duty):
                # a check try: PRFC's first hold with a known balance duty (warm start)
                self.hold = BalanceHold(self.gains, self.rules.max_duty, self.rules.learn_s,
                                        self.check.keep_factor, self.ramp_ohm_s,
                                        first_duty=self._try_duty)
                self.hold.start(target, r, t, 0.0, start_ohm=min(r, self.low + h), warm=True)
                self._d_lo, self._d_hi = math.inf, -math.inf
                self._d_win.clear()
                self._d_all.clear()
                self._event("hold", t, go)
                self._set("check", t)
            elif go:
                self.hold.start(target, r, t, 0.0, start_ohm=min(r, self.low + h), warm=False)
                self._event("hold", t, go)
                self._set("catch", t)
        elif st == "catch":
            self.tail.peak = max(self.tail.peak, d)
            self.duty = self.hold.update(r, t)
            if self.hold.phase is HoldPhase.KEEP:
                self.catch_duty = self.hold.balance
                self.duty = min(self.rules.max_duty, self.catch_duty)
                self._event("scan_start", t, f"catch learned {self.catch_duty:.2f} counts")
                self._set("scan", t)
        elif st == "scan":
            if t - self.since >= self.rules.step_s:
                self._next_step(t)
        elif st == "check":
            self.tail.peak = max(self.tail.peak, d)
            self.duty = self.hold.update(r, t)
            # the range of the displacement's mean over the last mean_s (the laser's steps
            # of about 5 um and its noise are not creep)
            self._d_win.append((t, d))
            self._d_all.append((t, d))
            while self._d_all[0][0] < t - self.check.early_s - 0.5:
                self._d_all.popleft()
            while self._d_win[0][0] <= t - self.check.mean_s:
                self._d_win.popleft()
            if t - self.since >= self.check.mean_s - 1e-9:
                m = sum(v for _, v in self._d_win) / len(self._d_win)
                self._d_lo, self._d_hi = min(self._d_lo, m), max(self._d_hi, m)
            drift = max(0.0, self._d_hi - self._d_lo)
            heading = self._heading_mm(t, drift)
            if heading:
                self._try_end(t, drift, heading)
            elif drift > self.check.max_drift_mm + 1e-9 or t - self.since >= self.check.hold_s:
                self._try_end(t, drift)
        if self.state == "cooling" and not self.cool_after and self._released():
            return self._output(self.result, True)
        if self.state == "cooling":
            why = self.tail.update(t, d, self.t_off)
            if why:
                done = self.result if why == "cooled" else why
                self._event(why, t, "")
                return self._output(done, True)
        return self._output(self.state, False)

    def _released(self) -> bool:
        """The hold (or its check) has ended: a release event (a ladder pulse that stays a
        plain pulse has none, and cools to its tail for identify)."""
        return any(e["kind"] == "release" for e in self._events)

    def _output(self, state: str, done: bool) -> Output:
        duties = [0] * self.n_wires
        if not done and self.duty > 0:
            if self.state in ("scan", "check"):
                self._acc += self.duty
                q = int(math.floor(self._acc + 0.5))
                self._acc -= q
                duties[self.k] = max(0, min(PWM_MAX, q))
            else:
                duties[self.k] = max(0, min(PWM_MAX, int(round(self.duty))))
        states = ["off"] * self.n_wires
        states[self.k] = self.state
        ref: list[float | None] = [None] * self.n_wires
        if self.state in ("catch", "scan", "check"):
            ref[self.k] = self.hold.reference
        return Output(duties=tuple(duties), states=tuple(states), state=state,
                      r_ref_ohm=tuple(ref), done=done)

    def events(self) -> list[dict]:
        return list(self._events)
