"""PRDFC: phase resistance with displacement feedback control (thesis chapter 5).

One displacement sensor sees the sum of the wires, so one wire moves at a
time. The reference is split into one part per wire, in order: wire k covers
``B_k < ref <= B_(k+1)`` with ``B_(k+1) - B_k`` its part (its identified
stroke minus a margin). Per wire:

``waiting``
    Off, above the part the reference is in.
``tracking``
    Displacement PI on the total displacement against ``ref`` (``approach``
    ``"reference"``, the default) or ``min(ref, B_(k+1))`` (``"part_end"``;
    the last wire always against ``ref``). Started bumplessly from the
    wire's duty. Against ``ref``, a wire whose part the reference exceeds
    keeps a positive error until the total reaches ``B_(k+1)``, so the
    hand-over needs no integral action (Ki = 0 works); against the part's
    end, a proportional loop settles short of it and never hands over.
``settling``, ``holding``
    When the reference asks for more than this wire's part and the total
    has reached ``B_(k+1) - handover_tol_mm``, the wire hands over: its duty ramps down to 0
    over ``handover_s`` (no jump), it cools through its no-strain range, and
    from its martensite start it is held at R_ms by the resistance hold of
    PRFC (:class:`smarig.control.hold.ResistanceHold`, same catch rule),
    started from ``hold_start_duty`` (or, with ``hold_warm_start``, the
    previous hold's mean duty). The
    next wire starts tracking at that sample, bumplessly from duty 0.
``released``
    When the reference falls below a held wire's part, the wires above the
    new part are released (power off) and the held wire of the new part
    tracks again, bumplessly from its hold duty. Held at R_ms, it extends at
    once (no cooling latency); a wire that was tracking keeps its loop until
    the error has taken its duty to 0.

``stall_s`` (off at 0, the default)
    A tracking wire that has given at least half its part and then gains less
    than ``stall_mm`` over ``stall_s`` (the last wire: ``stall_last_s``) while the
    reference asks for more (by more than twice ``stall_mm`` and than
    ``handover_tol_mm``) has stalled: it gives no more at a duty it can keep (a
    hot wire is thermally longer, and its ends transform only when the middle
    is far above Af; more heat then only heats it). A wire before the last
    hands over there, as if its part were full: its part ends at the
    displacement it reached and the parts above move down with it. The last
    wire's loop is capped at its duty (smoothed over ``STALL_DUTY_TAU_S``) when
    it reached its best displacement: it would otherwise wind up and heat the
    wire until the heat budget stops the run. The cap goes when the reference
    comes back within reach. The rule starts anew whenever the reference asks
    no more of the wire, and waits ``STALL_ARM_S`` more after each start of
    tracking and after each moment an unheated wire was asked nothing (the
    wire's dead time). The thesis: a split that asks a wire for more than it
    can give overheats it.

Events: ``handover`` (a wire passes the loop to the next), ``hold``,
``release`` (with ``t_s`` and the wire), ``stall`` (a wire stopped gaining:
handed over, or capped), for ``smarig analyze``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from smarig.control.base import Output, Sample
from smarig.control.hold import ResistanceHold
from smarig.control.pi import PIGains, PILoop
from smarig.control.prfc import PhaseResistances
from smarig.control.references import Reference
from smarig.signal.filters import TimedEMA
from smarig.types import PWM_MAX


@dataclass(frozen=True, slots=True)
class PRDFCSettings:
    """Settings of PRDFC.

    Parameters
    ----------
    reference : Reference
        mm against device time.
    parts_mm : tuple of float, mm
        Part of the reference per wire, in ``order``.
    phase : tuple of PhaseResistances
        Per wire (channel order).
    disp_gains : PIGains
        Displacement PI: counts/mm (thesis 1000), counts/(mm s).
    hold_gains : PIGains
        Resistance hold, counts/ohm and counts/(ohm s).
    order : tuple of int
        Wire indices from the first part to the last.
    handover_tol_mm : float, mm
        The total counts as at ``B_(k+1)`` within this.
    handover_s : float, s
        Duty ramp-down of the handing-over wire.
    approach : {"reference", "part_end"}
        What a wire other than the last tracks: the reference, or the
        reference capped at the end of its part (module docstring).
    hysteresis_ohm, detect_tau_s, settle_timeout_s :
        Catch rule of the hold (as in PRFC).
    hold_max_duty : tuple of float, PWM counts
    hold_learn_s, hold_ceiling_factor, hold_ramp_ohm_s :
        See :class:`smarig.control.hold.ResistanceHold`.
    cool_s : float, s
        The run goes on this long after the reference ends, every wire off.
    hold_start_duty : tuple of float, PWM counts
        Per wire (channel order; nan or absent: the duty at the catch, 0):
        the duty a wire's first hold starts from, about the duty that
        balances the wire's heat loss at its transformation front. Started
        from 0, the catch lets the wire re-transform (extend) until its
        integral has built that duty up.
    hold_warm_start : bool
        Later holds start from the mean duty of the wire's previous hold
        after its ``hold_learn_s`` catch instead of ``hold_start_duty``. Off
        by default: on sim:// each hold ends warmer than it started (R a
        thermometer under the catch loop), so warm starts creep up from hold
        to hold and the wire cools later (figures in docs/prdfc.md, "No warm
        start").
    stall_s : float, s
        A tracking wire that gains less than ``stall_mm`` over this long has
        stalled (module docstring); 0 turns the rule off.
    stall_mm : float, mm
    stall_last_s : float, s
        The last wire's window: capping its loop keeps it short of the reference
        for good, so it waits longer than a hand-over (a wire closing in on its
        reference slowly also gains little per second).
    """

    reference: Reference
    parts_mm: tuple[float, ...]
    phase: tuple[PhaseResistances, ...]
    disp_gains: PIGains
    hold_gains: PIGains
    order: tuple[int, ...] = ()
    handover_tol_mm: float = 0.01
    handover_s: float = 2.0
    hysteresis_ohm: float = 0.002
    detect_tau_s: float = 1.0
    settle_timeout_s: float = 40.0
    hold_max_duty: tuple[float, ...] = ()
    hold_learn_s: float = 10.0
    hold_ceiling_factor: float = 1.1
    hold_ramp_ohm_s: float = 1e-3
    cool_s: float = 60.0
    approach: str = "reference"
    hold_start_duty: tuple[float, ...] = ()
    hold_warm_start: bool = False
    stall_s: float = 0.0
    stall_mm: float = 0.005
    stall_last_s: float = 3.0


#: The stall rule waits this long after a wire starts tracking (on top of ``stall_s``):
#: a wire heated again from its hold or from martensite gives nothing for its dead time
#: (T_ab, about 2 s at 5 V), which is not a stall.
STALL_ARM_S = 3.0
#: ... counted again from a moment the reference asked nothing of a wire that was
#: heated at most this much (PWM counts): it cools meanwhile, and heated again it first
#: gives nothing for its dead time.
STALL_COLD_DUTY = 10.0
#: Time constant of the duty the stall rule remembers at a wire's best displacement, s.
STALL_DUTY_TAU_S = 1.0


class WireMode(enum.Enum):
    """What drives one wire of the PRDFC coordinator (its ``<wire>_state`` label)."""

    WAITING = "waiting"  # before the reference starts
    TRACKING = "tracking"  # the displacement PI drives it (its part of the reference)
    SETTLING = "settling"  # handed over: ramping down, waiting for the martensite start
    HOLDING = "holding"  # held at its caught resistance
    RELEASED = "released"  # heating off for good


# The members as module constants (an enum member lookup costs about 0.3 µs in Python
# 3.11, and the update reads them many times per frame).
_WAITING, _TRACKING, _SETTLING = WireMode.WAITING, WireMode.TRACKING, WireMode.SETTLING
_HOLDING, _RELEASED = WireMode.HOLDING, WireMode.RELEASED


class _W:
    __slots__ = ("mode", "pi", "hold", "duty", "since", "ramp_from", "ema", "r_min",
                 "r_max", "fell", "held_at", "h_sum", "h_n", "warm", "best", "best_t",
                 "d_ema", "best_duty", "capped", "tracked_at")

    def __init__(self, gains: PIGains, hold: ResistanceHold, detect_tau_s: float) -> None:
        self.mode = _WAITING
        self.pi = PILoop(gains, direction=1)
        self.hold = hold
        self.duty = 0.0
        self.since = 0.0
        self.ramp_from = 0.0
        self.ema = TimedEMA(detect_tau_s)  # R smoothed for the catch rule
        self.r_min = math.inf
        self.r_max = -math.inf
        self.fell = False
        self.held_at = math.nan
        self.h_sum, self.h_n = 0.0, 0
        self.warm = math.nan  # mean duty of the last hold after its catch
        # stall rule: the best displacement since tracking started, when it last grew
        # by stall_mm, the duty then (smoothed), and whether the last wire's loop is capped
        self.best, self.best_t = -math.inf, math.nan
        self.d_ema = TimedEMA(STALL_DUTY_TAU_S)
        self.best_duty = 0.0
        self.capped = False
        self.tracked_at = math.nan

    def start_tracking(self, ref: float, disp: float, t: float) -> None:
        """Tracking from now, bumplessly from the current duty (the stall rule anew)."""
        self.mode = _TRACKING
        self.pi.start(ref, disp, self.duty)
        self.best, self.best_t = disp, t
        self.d_ema.reset()
        self.best_duty = self.duty
        self.tracked_at = t
        if self.capped:
            self.pi.out_max, self.capped = float(PWM_MAX), False


class PRDFCController:
    """Tracks a displacement reference with one wire at a time (module docstring)."""

    def __init__(self, s: PRDFCSettings) -> None:
        n = len(s.phase)
        self.s = s
        self.n_wires = n
        self.order = s.order or tuple(range(n))
        if sorted(self.order) != list(range(n)) or len(s.parts_mm) != n:
            raise ValueError(f"order and parts_mm must cover the {n} wires once, got "
                             f"{self.order} and {s.parts_mm}")
        if s.approach not in ("reference", "part_end"):
            raise ValueError(f"approach must be 'reference' or 'part_end', got {s.approach!r}")
        bounds = [0.0]
        for p in s.parts_mm:
            bounds.append(bounds[-1] + p)
        self.bounds = bounds  # bounds[i] .. bounds[i+1]: part of self.order[i]
        cap = s.hold_max_duty or (60.0,) * n
        self._w = [_W(s.disp_gains, ResistanceHold(s.hold_gains, cap[k], s.hold_learn_s,
                                                   s.hold_ceiling_factor, s.hold_ramp_ohm_s),
                      s.detect_tau_s)
                   for k in range(n)]
        self._active = 0  # position in order of the tracking wire
        self._t_last = math.nan
        self._events: list[dict] = []

    def _ev(self, k: int, kind: str, t: float, detail: str = "") -> None:
        self._events.append({"wire": k, "kind": kind, "t_s": t, "detail": detail})

    def part_of(self, ref_mm: float) -> int:
        """Position in ``order`` of the part that contains ``ref_mm``."""
        for i in range(self.n_wires - 1):
            if ref_mm <= self.bounds[i + 1]:
                return i
        return self.n_wires - 1

    def _target(self, i: int, ref: float) -> float:
        if i == self.n_wires - 1 or self.s.approach == "reference":
            return ref
        return min(ref, self.bounds[i + 1])

    def update(self, sample: Sample) -> Output:
        t, s = sample.t_s, self.s
        ref = s.reference(t)
        dt = t - self._t_last if math.isfinite(self._t_last) else 1e-6
        dt = max(dt, 1e-6)
        self._t_last = t
        disp = sample.disp_mm
        a = self._active
        ka = self.order[a]
        wa = self._w[ka]
        if t >= s.reference.start_s and wa.mode == _WAITING:
            wa.start_tracking(self._target(a, ref), disp, t)
        if s.stall_s > 0.0 and wa.mode == _TRACKING:
            self._stall(a, wa, ref, disp, t)
        # Hand over upwards: the reference is beyond this part and the part is full.
        if (a < self.n_wires - 1 and wa.mode == _TRACKING and ref > self.bounds[a + 1]
                and disp >= self.bounds[a + 1] - s.handover_tol_mm):
            wa.mode, wa.since, wa.ramp_from = _SETTLING, t, wa.duty
            wa.ema.reset()
            wa.r_min, wa.r_max, wa.fell = math.inf, -math.inf, False
            nxt = self.order[a + 1]
            self._ev(ka, "handover", t, f"part full at {disp:.3f} mm: {self.bounds[a + 1]:.3f} mm")
            self._active = a = a + 1
            self._w[nxt].start_tracking(self._target(a, ref), disp, t)
        # Reference fell into a lower part: release above, the held wire tracks again.
        p = self.part_of(ref)
        if p < a:
            for i in range(p + 1, a + 1):
                k = self.order[i]
                w = self._w[k]
                if w.mode in (_SETTLING, _HOLDING):
                    w.mode, w.duty = _RELEASED, 0.0
                    self._ev(k, "release", t, f"reference {ref:.3f} mm below {self.bounds[i]:.3f} mm")
            kp = self.order[p]
            wp = self._w[kp]
            if wp.mode in (_SETTLING, _HOLDING) and t < s.reference.end_s:
                self._ev(kp, "release", t, f"reference {ref:.3f} mm: tracking again")
                wp.start_tracking(self._target(p, ref), disp, t)
            self._active = a = p
        # Per-wire outputs.
        states, refs = [], []
        for i, k in enumerate(self.order):
            w = self._w[k]
            r = sample.r_ohm[k]
            if w.mode == _TRACKING:
                w.duty = w.pi.update(self._target(i, ref), disp, dt)
                if i > a and w.duty <= 0.0:
                    w.mode = _RELEASED
            elif w.mode == _SETTLING:
                ramp = max(0.0, 1.0 - (t - w.since) / s.handover_s) if s.handover_s > 0 else 0.0
                w.duty = w.ramp_from * ramp
                self._catch(k, w, r, t)
            elif w.mode == _HOLDING:
                w.duty = w.hold.update(r, t)
                if t - w.held_at >= s.hold_learn_s:
                    w.h_sum += w.duty
                    w.h_n += 1
                    w.warm = w.h_sum / w.h_n
            else:
                w.duty = 0.0
        if t >= s.reference.end_s:  # the reference is over: everything off, record the cooling
            for k, w in enumerate(self._w):
                if w.mode in (_SETTLING, _HOLDING):
                    self._ev(k, "release", t, "reference ended")
                if w.mode != _RELEASED:
                    w.mode, w.duty = _RELEASED, 0.0
        for k, w in enumerate(self._w):
            states.append(w.mode.value)
            refs.append(w.hold.reference if w.mode == _HOLDING else
                        (self.s.phase[k].r_ms_ohm if w.mode == _SETTLING else None))
        done = t >= s.reference.end_s + s.cool_s
        return Output(tuple(int(round(w.duty)) for w in self._w), tuple(states),
                      "tracking" if t <= s.reference.end_s else "cooling", tuple(refs), ref, done)

    def _stall(self, a: int, w: _W, ref: float, disp: float, t: float) -> None:
        """The stall rule for the tracking wire at position ``a`` (module docstring)."""
        s = self.s
        duty = w.d_ema.update(w.duty, t)
        # short by no more than this, the wire is where it is asked to be (the laser's ADC
        # count is 5 um: a wire at its reference reads a count either side)
        near = max(s.handover_tol_mm, 2.0 * s.stall_mm)
        if w.capped:  # the last wire, capped: until the reference is back within reach
            if ref - disp <= near:
                w.pi.out_max, w.capped = float(PWM_MAX), False
                w.best, w.best_t, w.best_duty = disp, t, duty
            return
        if ref - disp <= near:  # nothing more asked of it: the rule starts anew
            w.best, w.best_t, w.best_duty = disp, t, duty
            if w.duty <= STALL_COLD_DUTY:  # and a wire left unheated has its dead time again
                w.tracked_at = t
            return
        if disp >= w.best + s.stall_mm:
            w.best, w.best_t, w.best_duty = disp, t, duty
            return
        last = a == self.n_wires - 1
        window = s.stall_last_s if last else s.stall_s
        lo, part = self.bounds[a], self.bounds[a + 1] - self.bounds[a]
        if (t - w.best_t < window or disp < lo + 0.5 * part
                or t - w.tracked_at < window + STALL_ARM_S):
            return
        k = self.order[a]
        if not last:  # hand over here: the part ends where the wire stopped
            shift = self.bounds[a + 1] - disp
            for i in range(a + 1, len(self.bounds)):
                self.bounds[i] -= shift
            self._ev(k, "stall", t, f"gained under {s.stall_mm:g} mm in {window:g} s at "
                     f"{disp:.3f} mm: its part ends there, not at {disp + shift:.3f} mm")
            return  # the hand-over below takes it (the part is now full)
        # the last wire: its loop capped at the (smoothed) duty of its best displacement
        cap = w.best_duty
        w.pi.out_max, w.capped = cap, True
        w.pi.start(ref, disp, min(w.duty, cap))
        self._ev(k, "stall", t, f"gained under {s.stall_mm:g} mm in {window:g} s at "
                 f"{disp:.3f} mm (reference {ref:.3f} mm): its loop capped at {cap:.1f} counts")

    def _catch(self, k: int, w: _W, r: float, t: float) -> None:
        """Settling -> holding at the martensite start (the PRFC catch rule)."""
        s, p = self.s, self.s.phase[k]
        if not math.isfinite(r):
            return
        ema = w.ema.update(r, t)
        timeout = t - w.since >= s.settle_timeout_s
        if t - w.since < s.handover_s and not timeout:
            return  # still ramping down: R is not yet the cooling wire's
        # Martensite start: R falls while the austenite cools (R a thermometer),
        # then turns up as martensite forms. A rise with no fall before it is the
        # heat of the ramp-down still arriving (the filtered R lags), not a turn.
        w.r_max = max(w.r_max, ema)
        if ema < w.r_min:
            w.r_min = ema
            w.fell = w.fell or w.r_max - w.r_min >= s.hysteresis_ohm
        turned = w.fell and ema >= w.r_min + s.hysteresis_ohm
        if not (turned or timeout):
            return
        # Hold where the front was caught (the minimum plus the turn), never above R_ms:
        # a target up at R_ms lets a wire whose front starts below R_ms extend down to it
        # first (the drift it cost is in docs/prdfc.md, "What SMA1 tracks").
        target = min(p.r_ms_ohm, w.r_min + s.hysteresis_ohm)
        first = s.hold_start_duty[k] if k < len(s.hold_start_duty) else math.nan
        duty0 = (w.warm if s.hold_warm_start and math.isfinite(w.warm) else
                 first if math.isfinite(first) else w.duty)
        w.hold.start(target, r, t, duty0, start_ohm=min(r, w.r_min + s.hysteresis_ohm))
        w.mode, w.held_at, w.h_sum, w.h_n = _HOLDING, t, 0.0, 0
        self._ev(k, "hold", t, ("settle timeout" if timeout and not turned else
                                f"R turned up at {w.r_min:.4f} ohm") + f": holding at {target:.4f} ohm")

    def events(self) -> list[dict]:
        return list(self._events)
