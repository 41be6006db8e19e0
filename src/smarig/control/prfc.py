"""PRFC: phase resistance feedback control of N >= 2 wires in series (thesis chapter 4).

A wire that has finished contracting is held at its martensite-start
resistance R_ms by a resistance PI (:mod:`smarig.control.hold`): it stays
contracted at the edge of the reverse transformation, so when it is released
it extends at once, without the cooling latency T_cd of binary control.

Coordination (the thesis's chapter 4), generalised to N wires taking turns in a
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
    :class:`smarig.control.hold.ResistanceHold`); if the minimum lies above R_ms (the wire passed
    its martensite start above the identified R_ms: a turn of ``3
    hysteresis_ohm``, at least ``3 detect_tau_s`` after heating off), it holds
    just above the minimum instead. After ``settle_timeout_s`` the hold starts whatever R
    does. The event's detail names the case.
``holding``
    The resistance hold: :class:`smarig.control.hold.ResistanceHold` (``hold_mode`` "catch", PI at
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
from smarig.control.hold import BalanceHold, ResistanceHold
from smarig.control.pi import PIGains
from smarig.signal.filters import TimedEMA
from smarig.types import SUPPLY_V, fast_new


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


class WireState(enum.Enum):
    MARTENSITE = "martensite"
    HEATING = "heating"
    SETTLING = "settling"
    HOLDING = "holding"
    RELEASED = "released"
    CUT = "cut"


# The members as module constants, for the per-frame update: ``WireState.HEATING`` is a
# lookup through the enum class (about 0.3 us in Python 3.11), read many times a frame.
_MARTENSITE, _HEATING, _SETTLING = WireState.MARTENSITE, WireState.HEATING, WireState.SETTLING
_HOLDING, _RELEASED, _CUT = WireState.HOLDING, WireState.RELEASED, WireState.CUT
_new_output = fast_new(Output)  # Output(...), built faster


@dataclass(frozen=True, slots=True)
class PRFCSettings:
    """Settings of the PRFC coordinator (all wires).

    Each field is the recipe key it comes from (``smarig.runner.closed_loop.build_prfc``):
    a key of ``controller`` or ``controller.heating`` by its own name (``heating.volts``
    is ``heat_volts``), a key of ``controller.hold`` with the prefix ``hold_`` (its
    ``kp``, ``ki``, ``kd`` together as ``hold_gains``); a key and its ``_per_wire``
    mapping are one tuple per wire (``hold.first_duty_per_wire`` is ``hold_first_duty``);
    ``phase_resistances`` is ``phase``, and ``names`` are the rig's wire names.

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
        Catch window of the learned hold ceiling (:class:`smarig.control.hold.ResistanceHold`).
    hold_ceiling_factor : float
        Learned ceiling over the catch window's mean duty (0: off).
    hold_ramp_ohm_s : float, ohm/s
        Rate at which the hold reference rises from where the transformation
        was caught to R_ms.
    hold_warm_start : bool
        Start each catch from the previous hold's keep duty of that wire.
    hold_update_s : float, s
        The commanded hold duty changes at most this often (0: every frame);
        the PI itself runs every frame.
    names : tuple of str
        Wire names, for event details.
    hold_mode : str
        ``"balance"``: :class:`smarig.control.hold.BalanceHold` (catch, then
        the learned balance duty); ``"catch"``: :class:`smarig.control.hold.ResistanceHold`.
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
    smoothed_end : bool
        R_af is tested on R smoothed once more (time constant ``smoothed_end_tau_s``),
        not on the filtered R, so that a single noisy frame does not end the
        heating early (docs/prfc.md, ``heating.smoothed_end``).
    hold_dither : bool
        Hold duties are dithered between neighbouring counts so that their mean
        is the fractional duty (a hold duty is at most ``hold_max_duty``, 60
        counts by default, so one count is a sizeable step; docs/prfc.md, the
        balance hold's dither).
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
    hold_warm_start: bool = True
    hold_update_s: float = 0.0
    names: tuple[str, ...] = ()
    hold_mode: str = "catch"
    hold_keep_factor: float = 1.05
    hold_balance_fraction: float = 0.5
    hold_balance_weight: float = 1.0
    hold_first_duty: tuple[float, ...] = ()
    hold_dither: bool = False
    smoothed_end: bool = False
    smoothed_end_tau_s: float = 0.25
    hold_early_ohm: float = 0.0


#: Time constant of the smoothing of R while heating, from which the peak and the
#: end of the fall are read, s.
HEAT_TURN_TAU_S = 0.25


class _Wire:
    """One wire's tracked state. Each smoothed signal is its own :class:`TimedEMA`
    (its own clock), reset when the phase that reads it begins."""

    __slots__ = ("state", "since", "cycles", "r_min", "ref", "hold", "duty", "released_at",
                 "r_peak", "heat_r", "smoothed_end_r", "settle_r", "cool_r", "cool_disp", "hist",
                 "sent", "sent_t", "carry", "last_min")

    def __init__(self, hold: ResistanceHold | BalanceHold, detect_tau_s: float,
                 smoothed_end_tau_s: float) -> None:
        self.state = WireState.MARTENSITE
        self.since = 0.0
        self.cycles = 0
        self.r_min = math.inf
        self.ref: float | None = None
        self.hold = hold
        self.duty = 0.0
        self.released_at = -math.inf
        self.r_peak = -math.inf
        #: heating: R for the peak and the turn (HEAT_TURN_TAU_S)
        self.heat_r = TimedEMA(HEAT_TURN_TAU_S)
        #: heating: R for the R_af test with ``smoothed_end`` (None: tau 0, R itself)
        self.smoothed_end_r = TimedEMA(smoothed_end_tau_s) if smoothed_end_tau_s > 0 else None
        #: settling: R for the turn-up (``detect_tau_s``)
        self.settle_r = TimedEMA(detect_tau_s)
        #: released: R and the displacement for the recovery (``detect_tau_s``)
        self.cool_r = TimedEMA(detect_tau_s)
        self.cool_disp = TimedEMA(detect_tau_s)
        self.hist: deque[tuple[float, float]] = deque()  # (t, smoothed displacement)
        self.sent: int | None = None  # the duty last commanded (None: none yet)
        self.sent_t = -math.inf
        self.carry = 0.0
        self.last_min = math.nan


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
        self._w = [_Wire(self._hold(k, cap[k]), settings.detect_tau_s, settings.smoothed_end_tau_s)
                   for k in range(n)]
        self._turn = 0  # position in self.order of the next wire to heat
        self._held: list[int] = []  # contracted wires, oldest first
        self._events: list[dict] = []
        self._done = False
        self._cut_reason = ""
        # per wire: the resistance at which a released wire counts as recovered
        self._level = [p.r_ms_ohm + settings.martensite_fraction * (p.r_mf_ohm - p.r_ms_ohm)
                       for p in settings.phase]  # fmt: skip
        self._states: tuple[str, ...] | None = None  # the wires' state labels (None: changed)

    def _hold(self, k: int, cap: float) -> ResistanceHold | BalanceHold:
        s = self.s
        if s.hold_mode == "balance":
            first = s.hold_first_duty[k] if k < len(s.hold_first_duty) else math.nan
            return BalanceHold(s.hold_gains, cap, s.hold_learn_s, s.hold_keep_factor,
                               s.hold_ramp_ohm_s, s.hold_balance_fraction, s.hold_balance_weight,
                               None if not math.isfinite(first) else first)
        return ResistanceHold(s.hold_gains, cap, s.hold_learn_s, s.hold_ceiling_factor,
                              s.hold_ramp_ohm_s)

    # -------------------------------------------------------------- helpers

    def _event(self, k: int, kind: str, t: float, detail: str = "") -> None:
        self._events.append({"wire": k, "kind": kind, "t_s": t, "detail": detail})

    def _set(self, k: int, state: WireState, t: float) -> None:
        w = self._w[k]
        w.state = state
        w.since = t
        self._states = None

    def _smooth_cooling(self, w: _Wire, r: float, t: float, disp_mm: float) -> None:
        """Released wire: smooth R and the displacement, keep ``flat_s`` of the latter."""
        if not math.isfinite(r):
            return
        # w.cool_r.update(r, t) and d = w.cool_disp.update(disp_mm, t), written out: the two
        # are reset and updated together, so they share their weight (ema_alpha)
        er, ed = w.cool_r, w.cool_disp
        vr, vd, t0 = er.value, ed.value, er.t_s
        if (math.isfinite(vr) and math.isfinite(vd) and math.isfinite(t0) and ed.t_s == t0
                and ed.tau_s == er.tau_s):
            dt = t - t0
            a = 1.0 - math.exp(-(0.0 if 0.0 > dt else dt) / er.tau_s)
            er.value = vr + (r - vr) * a
            ed.value = d = vd + (disp_mm - vd) * a
            er.t_s = ed.t_s = t
        else:
            er.update(r, t)
            d = ed.update(disp_mm, t)
        hist = w.hist
        hist.append((t, d))
        since = t - self.s.flat_s
        while len(hist) > 1 and hist[1][0] <= since:
            hist.popleft()

    def _is_martensite_again(self, k: int, t: float) -> bool:
        """Released wire ``k`` has recovered (see the module docstring); reads, changes nothing."""
        w, s = self._w[k], self.s
        dt = t - w.released_at
        if dt >= s.max_cool_s:
            return True
        hist = w.hist
        if dt < s.min_cool_s or not hist or hist[0][0] > t - s.flat_s + 0.1:
            return False
        return (w.cool_r.value >= self._level[k]
                and abs(w.cool_disp.value - hist[0][1]) < s.flat_mm)

    def wire(self, k: int) -> _Wire:
        """Wire ``k``'s tracked state (phase, hold, filters), for reports and tests."""
        return self._w[k]

    def release(self, k: int, t: float, why: str) -> None:
        """Power wire ``k`` off at ``t`` (``release`` event with ``why``); it cools to martensite."""
        w = self._w[k]
        self._set(k, _RELEASED, t)
        w.released_at = t
        w.cool_r.reset()
        w.cool_disp.reset()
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
        cycles = self.s.cycles
        for w in self._w:
            if w.cycles < cycles:
                return False
        return True

    # -------------------------------------------------------------- update

    def update(self, sample: Sample) -> Output:
        # Written for speed (it runs once per frame): the wires' states are exclusive, so
        # the branches are tested in the order of how often they occur.
        t = sample.t_s
        if not self._done:
            r_ohm = sample.r_ohm
            for k, w in enumerate(self._w):
                r = r_ohm[k]
                st = w.state
                if st is _HOLDING:
                    hold = w.hold
                    w.duty = hold.update(r, t)
                    w.ref = hold.reference
                elif st is _RELEASED:
                    self._smooth_cooling(w, r, t, sample.disp_mm)
                    if self._is_martensite_again(k, t):
                        self._set(k, _MARTENSITE, t)
                elif st is _HEATING:
                    if self._heating(k, w, r, t):
                        break  # the safety cut ended the programme
                elif st is _SETTLING and math.isfinite(r):
                    self._smooth_settling(w, r, t)
                    start = self._hold_start(k, r, t)
                    if start is not None:
                        self._start_hold(k, r, t, *start)
            if not self._done:
                self._schedule(sample)
        return self._output(t)

    def _heating(self, k: int, w: _Wire, r: float, t: float) -> bool:
        """Heating wire ``k`` at ``t``: end its heating, or cut (then True)."""
        s = self.s
        heated = t - w.since
        done = ""
        if heated >= s.min_heat_s and math.isfinite(r):
            self._smooth_heating(w, r, t)
            done = self._heating_end_reason(k, r)
        heat_time = self.heat_time[k]
        if not done and heated >= heat_time and self._contracting(k):
            done = f"heating time {heat_time:g} s"
        if done:
            self._event(k, "heat_off", t, done)
            self.settle(k, t)
        elif heated >= min(heat_time, self.max_heat[k]):
            p = s.phase[k]
            if heated >= heat_time:
                kind, why = "heating time", (
                    f"not contracting after its heating time of {heat_time:g} s: "
                    f"R {r:.4f} ohm has not fallen from R_as {p.r_as_ohm:.4f} "
                    f"towards R_af {p.r_af_ohm:.4f} ohm")
            else:
                kind, why = "heating limit", (
                    f"R_af not reached within {self.max_heat[k]:g} s of heating: "
                    f"R {r:.4f} ohm, R_af {p.r_af_ohm:.4f} ohm")
            self._event(k, "heat_off", t, kind)
            self._cut_all(k, t, why)
            return True
        return False

    @staticmethod
    def _smooth_heating(w: _Wire, r: float, t: float) -> None:
        """Heating wire: smooth R (finite) and track its peak and its minimum since the peak."""
        if w.smoothed_end_r is not None:
            w.smoothed_end_r.update(r, t)
        x = w.heat_r.update(r, t)
        if x > w.r_peak:
            w.r_peak = w.r_min = x  # the fall is measured from the peak on
        w.r_min = min(w.r_min, x)

    def _heating_end_reason(self, k: int, r: float) -> str:
        """Why heating wire k ends now ('' if it goes on): R_af reached, or R has
        stopped falling after falling most of the way from R_as to R_af (the
        contraction is over; more heat only overheats). Reads, changes nothing."""
        w, p, s = self._w[k], self.s.phase[k], self.s
        if not self._armed(k):
            return ""
        r_end = w.smoothed_end_r.value if s.smoothed_end and w.smoothed_end_r is not None else r
        if r_end <= p.r_af_ohm:
            return f"R_af reached: R {r_end:.4f} <= {p.r_af_ohm:.4f} ohm"
        if self._contracting(k) and w.heat_r.value >= w.r_min + s.hysteresis_ohm:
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
        w.settle_r.reset()
        w.ref = self.s.phase[k].r_ms_ohm
        self._held.append(k)
        # The heater reached R_af: release the oldest held wires beyond max_held.
        while len(self._held) > self.s.max_held:
            j = self._held[0]
            self.release(j, t, f"{self._name(k)} reached R_af")

    @staticmethod
    def _smooth_settling(w: _Wire, r: float, t: float) -> None:
        """Settling wire: smooth R (finite) and track its minimum."""
        w.r_min = min(w.r_min, w.settle_r.update(r, t))

    def _hold_start(self, k: int, r: float, t: float) -> tuple[float, str] | None:
        """The hold's target (ohm) and the ``hold`` event's detail if settling wire ``k``
        starts its hold now, else None. Reads, changes nothing."""
        w, p, s = self._w[k], self.s.phase[k], self.s
        x = w.settle_r.value
        target = p.r_ms_ohm
        early = (s.hold_early_ohm > 0 and isinstance(w.hold, BalanceHold)
                 and math.isfinite(w.hold.balance) and abs(w.last_min - p.r_ms_ohm) <= s.hysteresis_ohm
                 and t - w.since >= s.detect_tau_s)
        if early and x <= p.r_ms_ohm + s.hold_early_ohm:
            # The balance duty is known and this wire's front starts at its R_ms (its last
            # settling minimum was there): hold from above the front, before it transforms.
            return target, (f"R fell to {x:.4f} ohm, within {1e3 * s.hold_early_ohm:.1f} mOhm of R_ms "
                            f"{p.r_ms_ohm:.4f} ohm: balance duty before the front")
        if x >= w.r_min + s.hysteresis_ohm and w.r_min < p.r_ms_ohm + s.hysteresis_ohm:
            if w.r_min > p.r_ms_ohm - s.hysteresis_ohm:
                target = max(p.r_ms_ohm, w.r_min + s.hysteresis_ohm)
                return target, (f"R turned up at {w.r_min:.4f} ohm, near R_ms {p.r_ms_ohm:.4f}: "
                                f"holding at {target:.4f} ohm")
            return target, f"R turned up at {w.r_min:.4f} ohm: ramping to R_ms {p.r_ms_ohm:.4f} ohm"
        if x >= w.r_min + 3 * s.hysteresis_ohm and t - w.since >= 3 * s.detect_tau_s:
            # A clear turn far above R_ms (not the noise of a slowly cooling wire).
            return w.r_min + s.hysteresis_ohm, (f"R turned up at {w.r_min:.4f} ohm, above R_ms "
                                                f"{p.r_ms_ohm:.4f} ohm: holding there")
        if t - w.since >= s.settle_timeout_s:
            return target, f"settle timeout {s.settle_timeout_s:g} s: R {r:.4f} ohm"
        return None

    def _start_hold(self, k: int, r: float, t: float, target: float, why: str) -> None:
        """Settling wire ``k`` starts its resistance hold at ``target`` ohm (``hold`` event)."""
        w, s = self._w[k], self.s
        w.last_min = w.r_min
        w.hold.start(target, r, t, w.duty, start_ohm=min(r, w.r_min + s.hysteresis_ohm),
                     warm=s.hold_warm_start)
        w.ref = w.hold.reference
        self._set(k, _HOLDING, t)
        self._event(k, "hold", t, why)

    def _name(self, k: int) -> str:
        return self.s.names[k] if k < len(self.s.names) else f"wire {k}"

    def _schedule(self, sample: Sample) -> None:
        """Start the next heating, or end the programme."""
        t = sample.t_s
        s = self.s
        dwell = s.dwell_s
        for w in self._w:  # busy: a wire heats, settles, or has been held less than dwell_s
            st = w.state
            if st is _HEATING or st is _SETTLING or (st is _HOLDING and t - w.since < dwell):
                return
        if t < s.start_s:
            return
        k = self.order[self._turn]
        w = self._w[k]
        if w.cycles < s.cycles:
            if w.state is _MARTENSITE:
                w.cycles += 1
                w.r_peak, w.r_min = -math.inf, math.inf
                w.heat_r.reset()
                if w.smoothed_end_r is not None:
                    w.smoothed_end_r.reset()
                w.duty = float(self._heat_duty)
                w.ref = s.phase[k].r_af_ohm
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
        others_done = True  # every wire martensite or holding
        for w in self._w:
            if w.state is not _MARTENSITE and w.state is not _HOLDING:
                others_done = False
                break
        for j in list(self._held):
            if (others_done and self._w[j].state is _HOLDING
                    and t - self._w[j].since >= s.final_hold_s):
                self.release(j, t, "programme finished")
        for w in self._w:
            if w.state is not _MARTENSITE:
                return
        self._done = True

    def _output(self, t: float) -> Output:
        s = self.s
        dither, update_s = s.hold_dither, s.hold_update_s
        out: list[int] = []
        refs: list[float | None] = []
        heating = False
        for w in self._w:
            st = w.state
            duty = w.duty
            if st is _HOLDING and dither:
                # First-order error feedback: the mean of the integer duties is the
                # fractional hold duty (the wire's thermal time constant averages the
                # one-count steps).
                d = math.floor(duty + w.carry + 0.5)  # an int
                w.carry += duty - d
            else:
                d = 0 if duty == 0.0 else int(round(duty))  # a wire off: no rounding to do
                w.carry = 0.0
                if st is _HEATING:
                    heating = True
            if (update_s > 0 and st is _HOLDING
                    and t - w.sent_t < update_s and w.sent is not None):
                d = w.sent  # zero-order hold of the hold duty between updates
            elif d != w.sent:
                w.sent, w.sent_t = d, t
            out.append(d)
            refs.append(w.ref)
        states = self._states
        if states is None:
            states = self._states = tuple([w.state.value for w in self._w])
        if self._cut_reason:
            overall = "cut"
        elif self._done:
            overall = "done"
        elif heating:
            overall = "heating"
        else:
            overall = "holding" if self._held else "cooling"
        # Output(duties, states, state, r_ref_ohm, ref_mm, done)
        return _new_output(tuple(out), states, overall, tuple(refs), None, self._done)

    def events(self) -> list[dict]:
        return list(self._events)

    @property
    def cut_reason(self) -> str:
        """Why the safety cut ended the programme ('' if it did not)."""
        return self._cut_reason
