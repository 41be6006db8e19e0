"""PRFC: phase resistance feedback control of N >= 2 wires in series (thesis chapter 4).

A wire that has finished contracting is held at its martensite-start
resistance R_ms by a resistance PI (:class:`ResistanceHold`): it stays
contracted at the edge of the reverse transformation, so when it is released
it extends at once, without the cooling latency T_cd of binary control.

Coordination (digest section 5), generalised to N wires taking turns in a
ring: one wire heats at a time (full heating voltage until its filtered
resistance falls to R_af); it then settles (power off, R falls from R_af to
R_ms) and is held. When the next wire reaches R_af, the wire held longest is
released (power off) so that at most ``max_held`` wires stay contracted
(default 1: the thesis's two-wire scheme, where the usable stroke is one
wire's stroke at the faster cycle T_ab + T_bc + T_df, eq. 4-5).

States of one wire (``<wire>_state`` in frames.csv):

``martensite``
    Cold and extended, waiting for its turn. A released wire becomes
    martensite when its resistance has recovered to ``R_ms +
    martensite_fraction (R_mf - R_ms)`` and the displacement has reached its
    flat tail (changed by less than ``flat_mm`` over ``flat_s``; only the
    released wire moves then: the others are held or cold), or
    ``max_cool_s`` after its release. The resistance alone cannot tell the
    end of the extension: late in the tail, the rise from the transformation
    and the fall from cooling cancel. Its turn comes when it is the next in
    the ring and no other wire is heating or settling.
``heating``
    Full heating voltage. Once R has risen half way from R_af to R_as (the
    martensite rise), heating ends (``heat_off`` event) when R <= R_af, or when R
    has fallen at least half way from R_as to R_af and then stopped falling
    (turned up by ``hysteresis_ohm``: the contraction is over, more heat would
    only overheat). If neither happens within ``max_heat_s``, a safety cut
    (``cut`` event) ends the heating:
    every wire is switched off and the controller finishes with state
    ``cut``.
``settling``
    Power off while R falls to its minimum (the martensite start). The hold
    starts (``hold`` event) when the smoothed R has turned up by
    ``hysteresis_ohm`` from its minimum: the reverse transformation has begun.
    Its reference then ramps from there up to R_ms (from below, see
    :class:`ResistanceHold`); if the minimum lies above R_ms (the wire passed
    its martensite start above the identified R_ms: a turn of ``3
    hysteresis_ohm``, at least ``3 detect_tau_s`` after heating off), it holds
    just above the minimum instead. After ``settle_timeout_s`` the hold starts whatever R
    does. The event's detail names the case.
``holding``
    The resistance hold: :class:`ResistanceHold` (``hold_mode`` "catch", PI at
    the reference throughout) or :class:`smarig.control.hold.BalanceHold`
    ("balance": a PI catch while the wire's balance duty is unknown, then a
    constant duty just above that balance).
``released``
    Power off (``release`` event), extending; becomes ``martensite`` again by
    the rule above.
``cut``
    Switched off by the safety cut.

All thresholds are filtered resistances in ohm; times are device time in s.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass

from smarig.control.base import Output, Sample, volts_to_duty
from smarig.control.hold import BalanceHold, HoldPhase
from smarig.control.pi import PIGains, PILoop
from smarig.signal.filters import ema_alpha
from smarig.types import SUPPLY_V


@dataclass(frozen=True, slots=True)
class PhaseResistances:
    """The four corner resistances of a wire's major loop (thesis section 4) and its stroke.

    Parameters
    ----------
    r_mf_ohm : float, ohm
        Martensite finish: cold, at the start of heating.
    r_as_ohm : float, ohm
        Austenite start: the peak reached while heating before the stroke.
    r_af_ohm : float, ohm
        Austenite finish: end of contraction.
    r_ms_ohm : float, ohm
        Martensite start: where the displacement has fallen by 10 % on cooling.
    stroke_mm : float, mm
        Maximum displacement of the wire's major loop.
    """

    r_mf_ohm: float
    r_as_ohm: float
    r_af_ohm: float
    r_ms_ohm: float
    stroke_mm: float = math.nan


class ResistanceHold:
    """Resistance hold: keeps a contracted wire at the edge of its reverse transformation.

    Two phases, both PI loops on the filtered resistance, output in PWM counts:

    *catch* (the thesis's loop): more heat when R is above the reference
    (direction -1). When the hold starts the wire is cooling through its
    martensite start and re-transforming, which raises R, so heat stops it.
    The transformation cannot be undone by heat below the austenite start,
    so an overshoot of R costs stroke for good: the reference therefore
    starts at ``start_ohm`` (where the transformation was caught) and ramps
    up to the target at ``ramp_ohm_s``, approaching it from below.

    *keep*, after ``learn_s`` seconds: once the transformation has stopped,
    the phase fraction is frozen and R is a thermometer (it rises with
    temperature), so the catch loop's sign would now be positive feedback:
    heat raises R, which asks for more heat, and the wire runs away towards
    austenite (the thesis's "too much integral gain overheats and
    oscillates"). The keep loop heats when R is *below* its reference
    (direction +1), the reference being the resistance reached at the end of
    the catch (at least the target) plus ``keep_margin_ohm``, which keeps the
    wire a little warmer than its transformation front. Its output is capped
    at ``ceiling_factor`` times the catch's mean duty. Should R rise more
    than ``guard_ohm`` above the keep reference (the wire re-transforming),
    the catch starts again from there.

    With ``keep_gains`` None the catch loop runs for the whole hold (the
    thesis's structure), its output capped after ``learn_s`` as above.

    Parameters
    ----------
    gains : PIGains
        Catch loop: ``kp`` in counts/ohm (thesis 4000), ``ki`` in
        counts/(ohm s), ``kd`` in counts s/ohm.
    max_duty : float, PWM counts
        Hard cap of the hold duty.
    learn_s : float, s
        Length of the catch.
    ceiling_factor : float
        Cap after the catch over the catch's mean duty; 0: only ``max_duty``.
    ramp_ohm_s : float, ohm/s
        Rate of the catch reference ramp.
    keep_gains : PIGains or None
        Keep loop gains, counts/ohm and counts/(ohm s).
    keep_margin_ohm, guard_ohm : float, ohm
    """

    def __init__(self, gains: PIGains, max_duty: float = 60.0, learn_s: float = 10.0,
                 ceiling_factor: float = 1.1, ramp_ohm_s: float = 1e-3,
                 keep_gains: PIGains | None = None, keep_margin_ohm: float = 5e-4,
                 guard_ohm: float = 3e-3) -> None:
        self.gains = gains
        self.keep_gains = keep_gains
        self.loop = PILoop(gains, direction=-1, out_min=0.0, out_max=float(max_duty))
        self.max_duty = float(max_duty)
        self.learn_s = learn_s
        self.ceiling_factor = ceiling_factor
        self.ramp_ohm_s = ramp_ohm_s
        self.keep_margin_ohm = keep_margin_ohm
        self.guard_ohm = guard_ohm
        self.target = math.nan
        self.reference = math.nan
        self.ceiling = float(max_duty)
        self.phase = HoldPhase.CATCH
        self._start_ohm = math.nan
        self._t_last = math.nan
        self._t0 = math.nan
        self._sum = 0.0
        self._n = 0
        self._r_end = math.nan
        self._ema = math.nan
        self._keep_sum, self._keep_n = 0.0, 0
        self.last_keep_duty = math.nan
        self.warm_fraction = 1.0

    def start(self, target_ohm: float, r_ohm: float, t_s: float, current_duty: float,
              start_ohm: float | None = None, warm: bool = False) -> None:
        """Take over bumplessly from whatever drove the wire at ``current_duty`` counts.

        The catch reference ramps from ``start_ohm`` (default: the target) up
        to ``target_ohm``; a start above the target starts at the target.
        With ``warm``, the catch starts instead from ``warm_fraction`` (1.0)
        times the mean duty of the previous hold after its catch (when there
        was one): the duty that held this wire at its transformation front
        last time. A smaller fraction slows the wire's next contraction
        (docs/prfc.md, "Tried and not kept").
        """
        self.target = target_ohm
        duty = (self.warm_fraction * self.last_keep_duty if warm and math.isfinite(self.last_keep_duty)
                else current_duty)
        self._catch(r_ohm, t_s, duty, start_ohm)
        self.ceiling = self.max_duty
        self._keep_sum, self._keep_n = 0.0, 0

    def _catch(self, r_ohm: float, t_s: float, duty: float, start_ohm: float | None) -> None:
        self.phase = HoldPhase.CATCH
        self._start_ohm = self.target if start_ohm is None else min(start_ohm, self.target)
        self.reference = self._start_ohm
        self.loop = PILoop(self.gains, direction=-1, out_min=0.0, out_max=self.max_duty)
        self.loop.start(self.reference, r_ohm, min(duty, self.max_duty))
        self._t_last = t_s
        self._t0 = t_s
        self._sum, self._n = 0.0, 0
        self._r_end = math.nan
        self._ema = r_ohm

    def update(self, r_ohm: float, t_s: float) -> float:
        """Duty (PWM counts, float) for filtered resistance ``r_ohm`` at device time ``t_s``."""
        dt = t_s - self._t_last if math.isfinite(self._t_last) else 0.0
        self._t_last = t_s
        if not math.isfinite(r_ohm):
            return self.loop.last_output
        self._ema += (r_ohm - self._ema) * ema_alpha(dt, 1.0)
        if self.phase is _CATCH:
            ramp = self.ramp_ohm_s * (t_s - self._t0) if self.ramp_ohm_s > 0 else math.inf
            self.reference = min(self.target, self._start_ohm + ramp)
        elif self._ema > self.reference + self.guard_ohm:
            self._catch(r_ohm, t_s, self.loop.last_output, self._ema)
        out = self.loop.update(self.reference, r_ohm, max(dt, 1e-6))
        if self.phase is HoldPhase.CATCH and self._n >= 0:
            if t_s - self._t0 < self.learn_s:
                self._sum += out
                self._n += 1
                if t_s - self._t0 >= 0.7 * self.learn_s:
                    self._r_end = r_ohm if not math.isfinite(self._r_end) else (
                        self._r_end + 0.1 * (r_ohm - self._r_end))
            else:
                out = self._end_catch(r_ohm, out)
        else:
            self._keep_sum += out
            self._keep_n += 1
            self.last_keep_duty = self._keep_sum / self._keep_n
        return out

    def _end_catch(self, r_ohm: float, out: float) -> float:
        if self.ceiling_factor > 0 and self._n:
            self.ceiling = min(self.max_duty, max(1.0, self.ceiling_factor * self._sum / self._n))
        self._n = -1
        if self.keep_gains is not None:
            r_end = self._r_end if math.isfinite(self._r_end) else r_ohm
            self.reference = max(self.target, r_end) + self.keep_margin_ohm
            self.phase = HoldPhase.KEEP
            self.loop = PILoop(self.keep_gains, direction=1, out_min=0.0, out_max=self.ceiling)
            out = min(out, self.ceiling)
            self.loop.start(self.reference, r_ohm, out)
            return out
        self.loop.out_max = self.ceiling
        if out > self.ceiling:
            self.loop.start(self.reference, r_ohm, self.ceiling)
            out = self.ceiling
        return out


class WireState(enum.Enum):
    MARTENSITE = "martensite"
    HEATING = "heating"
    SETTLING = "settling"
    HOLDING = "holding"
    RELEASED = "released"
    CUT = "cut"


# The members as module constants: ``WireState.HEATING`` goes through the enum class's
# attribute lookup (about 0.3 µs in Python 3.11), and the update reads them many times
# per frame.
_MARTENSITE, _HEATING, _SETTLING = WireState.MARTENSITE, WireState.HEATING, WireState.SETTLING
_HOLDING, _RELEASED, _CUT = WireState.HOLDING, WireState.RELEASED, WireState.CUT
_CATCH = HoldPhase.CATCH


@dataclass(frozen=True, slots=True)
class PRFCSettings:
    """Settings of the PRFC coordinator (all wires).

    Parameters
    ----------
    phase : tuple of PhaseResistances
        One per wire, in channel order.
    hold_gains : PIGains
        Resistance-hold PI gains (counts/ohm, counts/(ohm s)).
    cycles : int
        Heating cycles per wire.
    heat_volts : float, V
        Heating voltage (PWM average of the 5 V supply, eq. 4-7).
    max_heat_s : tuple of float, s
        Per wire: the longest heating allowed to reach R_af before the safety cut.
    heat_s : tuple of float, s
        Per wire: the heating time (the thesis's "5 V for its heating time, until
        its resistance reaches R_af"): heating also ends when it has lasted this
        long, provided R has fallen at least 40 % of the way from R_as to R_af
        (the wire is contracting); a wire not contracting by then is cut.
        Empty or ``inf``: no heating time, heating ends at R_af only.
    min_heat_s : float, s
        R_af is not tested before this much heating (the filter's delay).
    hysteresis_ohm : float, ohm
        Band on the settling thresholds (about the filtered resistance's noise).
    detect_tau_s : float, s
        Time constant of the extra smoothing of R used for the settling
        decisions (not for the PI).
    settle_timeout_s : float, s
        Longest settling before the hold starts regardless.
    martensite_fraction : float
        A released wire counts as martensite again when R has recovered this
        fraction of the way from R_ms back to R_mf ...
    flat_s : float, s
    flat_mm : float, mm
        ... and the (smoothed) displacement changed by less than ``flat_mm``
        over the last ``flat_s``: the thesis's flat martensite tail.
    min_cool_s, max_cool_s : float, s
        Shortest and longest time after release before the wire may heat again.
    start_s : float, s
        Device time of the first heating (filter and displacement zero settle).
    final_hold_s : float, s
        Hold of the last wire after the last heating, before its release (which
        also waits until the other wires have finished extending).
    max_held : int
        Wires kept contracted at once (1 for the thesis's scheme).
    dwell_s : float, s
        Shortest hold before the next wire may heat (0: at once).
    order : tuple of int
        Wire indices in the order they take turns.
    hold_max_duty : tuple of float, PWM counts
        Per wire, the hard cap of the hold PI (default 60).
    hold_learn_s : float, s
        Catch window of the learned hold ceiling (:class:`ResistanceHold`).
    hold_ceiling_factor : float
        Learned ceiling over the catch window's mean duty (0: off).
    hold_ramp_ohm_s : float, ohm/s
        Rate at which the hold reference rises from where the transformation
        was caught to R_ms.
    keep_gains : PIGains or None
        Gains of the keep loop after the catch (None: the catch loop holds
        throughout), counts/ohm and counts/(ohm s).
    keep_margin_ohm : float, ohm
        Keep reference above the resistance reached by the catch.
    warm_start : bool
        Start each catch from the previous hold's keep duty of that wire.
    hold_update_s : float, s
        The commanded hold duty changes at most this often (0: every frame);
        the PI itself runs every frame.
    names : tuple of str
        Wire names, for event details.
    hold_mode : str
        ``"balance"``: :class:`smarig.control.hold.BalanceHold` (catch, then
        the learned balance duty); ``"catch"``: :class:`ResistanceHold`.
    hold_keep_factor : float
        Balance hold: keep duty over the learned balance duty.
    hold_balance_fraction, hold_balance_weight : float
        Balance hold: the last fraction of the catch averaged, and the weight
        of a new catch in the learned balance.
    hold_first_duty : tuple of float
        Balance hold, per wire: balance duty assumed before the first hold
        (counts; NaN or empty: learned by the first catch).
    hold_early_ohm : float, ohm
        Balance hold: a wire whose balance duty is known and whose last settling
        minimum lay within ``hysteresis_ohm`` of its R_ms starts its hold when
        the smoothed R has fallen to R_ms + this (0: off), i.e. just above its
        front instead of after the turn-up.
    heat_end_smoothed : bool
        R_af is tested on R smoothed once more (time constant ``heat_end_tau_s``),
        not on the filtered R:
        a single noisy frame (about 1 mOhm) no longer ends the heating 2-3 K
        early, which scattered the stroke, and so the held level, by up to
        0.04 mm (SMA2 on sim://).
    hold_dither : bool
        Hold duties are dithered between neighbouring counts so that their mean
        is the fractional duty (one count is 4-9 % of a hold duty of 11-25).
    """

    phase: tuple[PhaseResistances, ...]
    hold_gains: PIGains
    cycles: int = 5
    heat_volts: float = SUPPLY_V
    max_heat_s: tuple[float, ...] = ()
    heat_s: tuple[float, ...] = ()
    min_heat_s: float = 0.5
    hysteresis_ohm: float = 0.002
    detect_tau_s: float = 1.0
    settle_timeout_s: float = 40.0
    martensite_fraction: float = 0.9
    flat_s: float = 5.0
    flat_mm: float = 0.01
    min_cool_s: float = 5.0
    max_cool_s: float = 90.0
    start_s: float = 2.0
    final_hold_s: float = 2.0
    max_held: int = 1
    dwell_s: float = 0.0
    order: tuple[int, ...] = ()
    hold_max_duty: tuple[float, ...] = ()
    hold_learn_s: float = 10.0
    hold_ceiling_factor: float = 1.1
    hold_ramp_ohm_s: float = 1e-3
    keep_gains: PIGains | None = None
    keep_margin_ohm: float = 5e-4
    warm_start: bool = True
    hold_update_s: float = 0.0
    names: tuple[str, ...] = ()
    hold_mode: str = "catch"
    hold_keep_factor: float = 1.05
    hold_balance_fraction: float = 0.5
    hold_balance_weight: float = 1.0
    hold_first_duty: tuple[float, ...] = ()
    hold_dither: bool = False
    heat_end_smoothed: bool = False
    heat_end_tau_s: float = 0.25
    hold_early_ohm: float = 0.0


class _Wire:
    __slots__ = ("state", "since", "cycles", "r_min", "ref", "hold", "duty", "released_at",
                 "ema", "t_ema", "r_peak", "hist", "d_ema", "sent", "sent_t", "carry",
                 "last_min", "end_ema")

    def __init__(self, hold: ResistanceHold | BalanceHold) -> None:
        self.state = _MARTENSITE
        self.since = 0.0
        self.cycles = 0
        self.r_min = math.inf
        self.ref: float | None = None
        self.hold = hold
        self.duty = 0.0
        self.released_at = -math.inf
        self.ema = math.nan
        self.t_ema = math.nan
        self.r_peak = -math.inf
        self.hist: deque[tuple[float, float]] = deque()
        self.d_ema = math.nan
        self.sent = -1
        self.sent_t = -math.inf
        self.carry = 0.0
        self.last_min = math.nan
        self.end_ema = math.nan


class PRFCController:
    """The PRFC coordinator: one state machine per wire (see the module docstring)."""

    def __init__(self, settings: PRFCSettings) -> None:
        n = len(settings.phase)
        if n < 2:
            raise ValueError(f"PRFC coordinates at least 2 wires, got {n}")
        self.s = settings
        self.n_wires = n
        self.order = settings.order or tuple(range(n))
        if sorted(self.order) != list(range(n)):
            raise ValueError(f"order must list each of the {n} wires once, got {self.order}")
        self.max_heat = settings.max_heat_s or (10.0,) * n
        self.heat_time = settings.heat_s or (math.inf,) * n
        if len(self.heat_time) != n:
            raise ValueError(f"heat_s needs one value per wire ({n}), got {len(self.heat_time)}")
        self._heat_duty = volts_to_duty(settings.heat_volts)
        cap = settings.hold_max_duty or (60.0,) * n
        if settings.hold_mode not in ("catch", "balance"):
            raise ValueError(f"hold_mode must be 'catch' or 'balance', got {settings.hold_mode!r}")
        self._w = [_Wire(self._hold(k, cap[k])) for k in range(n)]
        self._turn = 0  # position in self.order of the next wire to heat
        self._held: list[int] = []  # contracted wires, oldest first
        self._events: list[dict] = []
        self._done = False
        self._cut_reason = ""

    def _hold(self, k: int, cap: float) -> ResistanceHold | BalanceHold:
        s = self.s
        if s.hold_mode == "balance":
            first = s.hold_first_duty[k] if k < len(s.hold_first_duty) else math.nan
            return BalanceHold(s.hold_gains, cap, s.hold_learn_s, s.hold_keep_factor,
                               s.hold_ramp_ohm_s, s.hold_balance_fraction, s.hold_balance_weight,
                               None if not math.isfinite(first) else first)
        return ResistanceHold(s.hold_gains, cap, s.hold_learn_s, s.hold_ceiling_factor,
                              s.hold_ramp_ohm_s, s.keep_gains, s.keep_margin_ohm)

    # -------------------------------------------------------------- helpers

    def _event(self, k: int, kind: str, t: float, detail: str = "") -> None:
        self._events.append({"wire": k, "kind": kind, "t_s": t, "detail": detail})

    def _set(self, k: int, state: WireState, t: float) -> None:
        w = self._w[k]
        w.state = state
        w.since = t

    def _recovered(self, k: int, r: float, t: float, disp_mm: float) -> bool:
        """A released wire is martensite again (see the module docstring)."""
        w, s = self._w[k], self.s
        if w.state is _MARTENSITE:
            return True
        if w.state is not _RELEASED:
            return False
        hist = w.hist
        if math.isfinite(r):
            # self._alpha(t, w), written out
            te = w.t_ema
            dt = t - te if math.isfinite(te) else 0.0
            a = 1.0 - math.exp(-(0.0 if 0.0 > dt else dt) / (s.detect_tau_s))
            ema, d_ema = w.ema, w.d_ema
            w.ema = r if not math.isfinite(ema) else ema + (r - ema) * a
            w.d_ema = d_ema = disp_mm if not math.isfinite(d_ema) else d_ema + (disp_mm - d_ema) * a
            w.t_ema = t
            hist.append((t, d_ema))
            while len(hist) > 1 and hist[1][0] <= t - s.flat_s:
                hist.popleft()
        dt = t - w.released_at
        if dt >= s.max_cool_s:
            return True
        if dt < s.min_cool_s or not hist or hist[0][0] > t - s.flat_s + 0.1:
            return False
        p = s.phase[k]
        level = p.r_ms_ohm + s.martensite_fraction * (p.r_mf_ohm - p.r_ms_ohm)
        return w.ema >= level and abs(w.d_ema - w.hist[0][1]) < s.flat_mm

    def wire(self, k: int) -> _Wire:
        """Wire ``k``'s tracked state (phase, hold, filters), for reports and tests."""
        return self._w[k]

    def release(self, k: int, t: float, why: str) -> None:
        """Power wire ``k`` off at ``t`` (``release`` event with ``why``); it cools to martensite."""
        w = self._w[k]
        self._set(k, _RELEASED, t)
        w.released_at = t
        w.ema, w.t_ema, w.d_ema = math.nan, math.nan, math.nan
        w.hist.clear()
        w.duty = 0.0
        w.ref = None
        if k in self._held:
            self._held.remove(k)
        self._event(k, "release", t, why)

    def _cut_all(self, k: int, t: float, why: str) -> None:
        self._event(k, "cut", t, why)
        for j, w in enumerate(self._w):
            if w.state is _HEATING and j != k:
                self._event(j, "heat_off", t, "safety cut of another wire")
            if w.state in (_HOLDING, _SETTLING):
                self._event(j, "release", t, "safety cut")
            w.duty = 0.0
            w.ref = None
            self._set(j, _CUT, t)
        self._held.clear()
        self._done = True
        self._cut_reason = why

    def _all_cycles_started(self) -> bool:
        return all(w.cycles >= self.s.cycles for w in self._w)

    # -------------------------------------------------------------- update

    def update(self, sample: Sample) -> Output:
        t = sample.t_s
        s = self.s
        if not self._done:
            r_ohm = sample.r_ohm
            for k, w in enumerate(self._w):
                r = r_ohm[k]
                st = w.state
                if st is _HOLDING:
                    w.duty = w.hold.update(r, t)
                    w.ref = w.hold.reference
                elif st is _RELEASED:
                    if self._recovered(k, r, t, sample.disp_mm):
                        self._set(k, _MARTENSITE, t)
                elif st is _HEATING:
                    p = s.phase[k]
                    heated = t - w.since
                    done = self._heating_done(k, r, t) if heated >= s.min_heat_s else ""
                    if not done and heated >= self.heat_time[k] and self._contracting(k):
                        done = f"heating time {self.heat_time[k]:g} s"
                    if done:
                        self._event(k, "heat_off", t, done)
                        self.settle(k, t)
                    elif heated >= min(self.heat_time[k], self.max_heat[k]):
                        if heated >= self.heat_time[k]:
                            kind, why = "heating time", (
                                f"not contracting after its heating time of {self.heat_time[k]:g} s: "
                                f"R {r:.4f} ohm has not fallen from R_as {p.r_as_ohm:.4f} "
                                f"towards R_af {p.r_af_ohm:.4f} ohm")
                        else:
                            kind, why = "heating limit", (
                                f"R_af not reached within {self.max_heat[k]:g} s of heating: "
                                f"R {r:.4f} ohm, R_af {p.r_af_ohm:.4f} ohm")
                        self._event(k, "heat_off", t, kind)
                        self._cut_all(k, t, why)
                        break
                elif st is _SETTLING:
                    self._settling(k, r, t)
            if not self._done:
                self._schedule(sample)
        return self._output(t)

    def _heating_done(self, k: int, r: float, t: float) -> str:
        """Why heating wire k ends now ('' if it goes on): R_af reached, or R has
        stopped falling after falling most of the way from R_as to R_af (the
        contraction is over; more heat only overheats)."""
        w, p, s = self._w[k], self.s.phase[k], self.s
        if not math.isfinite(r):
            return ""
        a_end = self._alpha(t, w, s.heat_end_tau_s) if s.heat_end_tau_s > 0 else 1.0
        w.end_ema = r if not math.isfinite(w.end_ema) else w.end_ema + (r - w.end_ema) * a_end
        w.ema = r if not math.isfinite(w.ema) else w.ema + (r - w.ema) * self._alpha(t, w, 0.25)
        w.t_ema = t
        if w.ema > w.r_peak:
            w.r_peak = w.r_min = w.ema  # the fall is measured from the peak on
        w.r_min = min(w.r_min, w.ema)
        if not self._armed(k):
            return ""
        r_end = w.end_ema if s.heat_end_smoothed else r
        if r_end <= p.r_af_ohm:
            return f"R_af reached: R {r_end:.4f} <= {p.r_af_ohm:.4f} ohm"
        if self._contracting(k) and w.ema >= w.r_min + s.hysteresis_ohm:
            return (f"R stopped falling at {w.r_min:.4f} ohm, above R_af {p.r_af_ohm:.4f} ohm: "
                    "contraction over")
        return ""

    def _armed(self, k: int) -> bool:
        """Heating wire k's smoothed R has risen half way from R_af to R_as: only then
        do the end tests apply (a wire heated before it recovered, after a cooling
        timeout, may start below R_af)."""
        w, p = self._w[k], self.s.phase[k]
        return w.r_peak >= p.r_af_ohm + 0.5 * (p.r_as_ohm - p.r_af_ohm)

    def _contracting(self, k: int) -> bool:
        """Heating wire k is armed and its smoothed R has since fallen at least 40 % of
        the way from R_as to R_af."""
        w, p = self._w[k], self.s.phase[k]
        return self._armed(k) and w.r_peak - w.r_min >= 0.4 * (p.r_as_ohm - p.r_af_ohm)

    def settle(self, k: int, t: float) -> None:
        """Wire ``k`` reached R_af at ``t``: stop heating, hold it from its minimum resistance
        (releasing the oldest held wires beyond ``max_held``)."""
        w = self._w[k]
        self._set(k, _SETTLING, t)
        w.duty = 0.0
        w.r_min = math.inf
        w.ema = math.nan
        w.t_ema = math.nan
        w.ref = self.s.phase[k].r_ms_ohm
        self._held.append(k)
        # The heater reached R_af: release the oldest held wires beyond max_held.
        while len(self._held) > self.s.max_held:
            j = self._held[0]
            self.release(j, t, f"{self._name(k)} reached R_af")

    def _settling(self, k: int, r: float, t: float) -> None:
        w, p, s = self._w[k], self.s.phase[k], self.s
        if not math.isfinite(r):
            return
        w.ema = r if not math.isfinite(w.ema) else w.ema + (r - w.ema) * self._alpha(t, w)
        w.t_ema = t
        w.r_min = min(w.r_min, w.ema)
        target, why = p.r_ms_ohm, ""
        early = (s.hold_early_ohm > 0 and isinstance(w.hold, BalanceHold)
                 and math.isfinite(w.hold.balance) and abs(w.last_min - p.r_ms_ohm) <= s.hysteresis_ohm
                 and t - w.since >= s.detect_tau_s)
        if early and w.ema <= p.r_ms_ohm + s.hold_early_ohm:
            # The balance duty is known and this wire's front starts at its R_ms (its last
            # settling minimum was there): hold from above the front, before it transforms.
            why = (f"R fell to {w.ema:.4f} ohm, within {1e3 * s.hold_early_ohm:.1f} mOhm of R_ms "
                   f"{p.r_ms_ohm:.4f} ohm: balance duty before the front")
        elif w.ema >= w.r_min + s.hysteresis_ohm and w.r_min < p.r_ms_ohm + s.hysteresis_ohm:
            why = f"R turned up at {w.r_min:.4f} ohm: ramping to R_ms {p.r_ms_ohm:.4f} ohm"
            if w.r_min > p.r_ms_ohm - s.hysteresis_ohm:
                target = max(p.r_ms_ohm, w.r_min + s.hysteresis_ohm)
                why = f"R turned up at {w.r_min:.4f} ohm, near R_ms {p.r_ms_ohm:.4f}: holding at {target:.4f} ohm"
        elif w.ema >= w.r_min + 3 * s.hysteresis_ohm and t - w.since >= 3 * s.detect_tau_s:
            # A clear turn far above R_ms (not the noise of a slowly cooling wire).
            target = w.r_min + s.hysteresis_ohm
            why = f"R turned up at {w.r_min:.4f} ohm, above R_ms {p.r_ms_ohm:.4f} ohm: holding there"
        elif t - w.since >= s.settle_timeout_s:
            why = f"settle timeout {s.settle_timeout_s:g} s: R {r:.4f} ohm"
        else:
            return
        w.last_min = w.r_min
        w.hold.start(target, r, t, w.duty, start_ohm=min(r, w.r_min + s.hysteresis_ohm),
                     warm=s.warm_start)
        w.ref = w.hold.reference
        self._set(k, _HOLDING, t)
        self._event(k, "hold", t, why)

    def _alpha(self, t: float, w: _Wire, tau_s: float | None = None) -> float:
        dt = t - w.t_ema if math.isfinite(w.t_ema) else 0.0
        return ema_alpha(dt, tau_s or self.s.detect_tau_s)

    def _name(self, k: int) -> str:
        return self.s.names[k] if k < len(self.s.names) else f"wire {k}"

    def _schedule(self, sample: Sample) -> None:
        """Start the next heating, or end the programme."""
        t = sample.t_s
        if t < self.s.start_s:
            return
        dwell = self.s.dwell_s
        for w in self._w:
            st = w.state
            if st is _HEATING or st is _SETTLING or (
                    st is _HOLDING and t - w.since < dwell):
                return  # busy
        k = self.order[self._turn]
        w = self._w[k]
        if w.cycles < self.s.cycles:
            if w.state is _MARTENSITE:
                w.cycles += 1
                w.r_peak, w.r_min, w.ema, w.t_ema = -math.inf, math.inf, math.nan, math.nan
                w.end_ema = math.nan
                w.duty = float(self._heat_duty)
                w.ref = self.s.phase[k].r_af_ohm
                self._set(k, _HEATING, t)
                self._event(k, "heat_on", t, f"cycle {w.cycles}")
                self._turn = (self._turn + 1) % self.n_wires
            return
        if not self._all_cycles_started():
            self._turn = (self._turn + 1) % self.n_wires
            return
        # Programme over: release what is held once the other wires have finished
        # extending (so their tails are not mixed with its own) and it has been held
        # final_hold_s, then wait for martensite.
        others_done = all(w.state in (_MARTENSITE, _HOLDING) for w in self._w)
        for j in list(self._held):
            if (others_done and self._w[j].state is _HOLDING
                    and t - self._w[j].since >= self.s.final_hold_s):
                self.release(j, t, "programme finished")
        if all(w.state is _MARTENSITE for w in self._w):
            self._done = True

    def _output(self, t: float) -> Output:
        out: list[int] = []
        s = self.s
        dither, update_s = s.hold_dither, s.hold_update_s
        holding = _HOLDING
        heating = False
        for w in self._w:
            st = w.state
            if st is _HEATING:
                heating = True
            d = int(round(w.duty))
            if st is holding and dither:
                # First-order error feedback: the mean of the integer duties is the
                # fractional hold duty (the wire's thermal time constant, ~14 s,
                # averages the one-count steps).
                d = int(math.floor(w.duty + w.carry + 0.5))
                w.carry += w.duty - d
            else:
                w.carry = 0.0
            if st is holding and update_s > 0 and t - w.sent_t < update_s and w.sent >= 0:
                d = w.sent  # zero-order hold of the hold duty between updates
            elif d != w.sent:
                w.sent, w.sent_t = d, t
            out.append(d)
        if self._cut_reason:
            overall = "cut"
        elif self._done:
            overall = "done"
        elif heating:
            overall = "heating"
        else:
            overall = "holding" if self._held else "cooling"
        # positional: duties, states, state, r_ref_ohm, ref_mm, done
        return Output(tuple(out), tuple([w.state._value_ for w in self._w]), overall,
                      tuple([w.ref for w in self._w]), None, self._done)

    def events(self) -> list[dict]:
        return list(self._events)

    @property
    def cut_reason(self) -> str:
        """Why the safety cut ended the programme ('' if it did not)."""
        return self._cut_reason
