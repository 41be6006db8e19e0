"""The resistance holds: what keeps a contracted wire at its martensite start R_ms.

:class:`ResistanceHold` is the thesis's hold: a PI on the filtered resistance
with a duty ceiling learned from its first ``learn_s`` (PRDFC's hold, and PRFC's
with ``hold.mode: catch``). :class:`BalanceHold` (PRFC's ``hold.mode: balance``,
the recipe's choice) ends in the duty that balances the wire's loss.

Why not a resistance loop for the whole hold (docs/prfc.md, "The resistance
hold", has the figures): at the transformation front, the filtered resistance
of a held wire is V-shaped in temperature. Cooling past the front
re-transforms the wire and raises R; warming off the front freezes the phase
fraction and raises R too, by the metal's own temperature coefficient, by
amounts of the order of the filtered R's noise. A signed loop on R is
therefore right on one side of the front only, and the heat that holds the
wire must be found otherwise: a contracted wire whose phase fraction is frozen stays at a fixed
temperature under a constant duty, the one where the Joule power balances the
loss, P = h A (T - T_amb).

:class:`BalanceHold` therefore works in two phases:

*catch* (the thesis's loop, ``learn_s`` long, only while the wire's balance
duty is unknown): PI on the filtered resistance, more heat when R is above
the reference (direction -1), output in PWM counts, clamping anti-windup,
bumpless start from the duty it takes over. While the wire sits on its front
this is negative feedback and finds the balance duty. The reference ramps
from where the transformation was caught up to the target at ``ramp_ohm_s``
(from below: an overshoot of R costs stroke for good). The balance duty is
the mean catch output over its last ``balance_fraction`` (after the start
transient).

*keep*: a constant duty, ``keep_factor`` times the balance duty, slightly
above the balance so the wire warms a little off its front, where the
transformation is frozen, instead of creeping down it.

A warm start (the balance known, from an earlier hold of the wire or from
``first_duty``) goes straight to *keep*. With ``catch_when_warm`` it runs a
catch from the balance duty instead and blends its mean in with weight
``balance_weight``; the catch's positive feedback off the front can then
push the duty up to its cap (docs/prfc.md, "Tried and not kept"), so the PRFC
recipe does not use it. Either way the learned value does not compound from
cycle to cycle, as a warm start from the previous keep duty does.
"""

from __future__ import annotations

import enum
import math

from smarig.control.pi import PIGains, PILoop


class HoldPhase(enum.Enum):
    """Where a resistance hold is: catching the transformation front (the reference
    ramps to the target, the PI takes over bumplessly), or keeping the wire there."""

    CATCH = "catch"
    KEEP = "keep"


_KEEP = HoldPhase.KEEP  # read every frame: a module constant (enum lookups are slow)


class ResistanceHold:
    """Resistance hold: keeps a contracted wire at the edge of its reverse transformation.

    One PI loop on the filtered resistance for the whole hold (the thesis's
    structure), output in PWM counts: more heat when R is above the reference
    (direction -1). When the hold starts the wire is cooling through its
    martensite start and re-transforming, which raises R, so heat stops it.
    The transformation cannot be undone by heat below the austenite start,
    so an overshoot of R costs stroke for good: the reference therefore
    starts at ``start_ohm`` (where the transformation was caught) and ramps
    up to the target at ``ramp_ohm_s``, approaching it from below.

    Phases (:class:`HoldPhase`): *catch*, the first ``learn_s`` seconds, in
    which the loop is capped at ``max_duty`` only; then *keep*, the same loop
    capped at ``ceiling_factor`` times the catch's mean duty. Once the
    transformation has stopped, the phase fraction is frozen and R is a
    thermometer (it rises with temperature), so the loop's sign is positive
    feedback there: heat raises R, which asks for more heat, and the wire runs
    away towards austenite (the thesis's "too much integral gain overheats and
    oscillates"). The ceiling bounds that runaway.

    Parameters
    ----------
    gains : PIGains
        ``kp`` in counts/ohm (thesis 4000), ``ki`` in counts/(ohm s), ``kd``
        in counts s/ohm.
    max_duty : float, PWM counts
        Hard cap of the hold duty.
    learn_s : float, s
        Length of the catch.
    ceiling_factor : float
        Cap after the catch over the catch's mean duty; 0: only ``max_duty``.
    ramp_ohm_s : float, ohm/s
        Rate of the catch reference ramp.
    """

    def __init__(self, gains: PIGains, max_duty: float = 60.0, learn_s: float = 10.0,
                 ceiling_factor: float = 1.1, ramp_ohm_s: float = 1e-3) -> None:
        self.gains = gains
        self.loop = PILoop(gains, direction=-1, out_min=0.0, out_max=float(max_duty))
        self.max_duty = float(max_duty)
        self.learn_s = learn_s
        self.ceiling_factor = ceiling_factor
        self.ramp_ohm_s = ramp_ohm_s
        self.target = math.nan
        self.reference = math.nan
        self.ceiling = float(max_duty)
        self.phase = HoldPhase.CATCH
        self._start_ohm = math.nan
        self._t_last = math.nan
        self._t0 = math.nan
        self._catch_sum, self._catch_n = 0.0, 0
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
        self.phase = HoldPhase.CATCH
        self._start_ohm = self.target if start_ohm is None else min(start_ohm, self.target)
        self.reference = self._start_ohm
        self.loop = PILoop(self.gains, direction=-1, out_min=0.0, out_max=self.max_duty)
        self.loop.start(self.reference, r_ohm, min(duty, self.max_duty))
        self._t_last = t_s
        self._t0 = t_s
        self._catch_sum, self._catch_n = 0.0, 0
        self.ceiling = self.max_duty
        self._keep_sum, self._keep_n = 0.0, 0

    def update(self, r_ohm: float, t_s: float) -> float:
        """Duty (PWM counts, float) for filtered resistance ``r_ohm`` at device time ``t_s``."""
        dt = t_s - self._t_last if math.isfinite(self._t_last) else 0.0
        self._t_last = t_s
        if not math.isfinite(r_ohm):
            return self.loop.last_output
        ramp = self.ramp_ohm_s * (t_s - self._t0) if self.ramp_ohm_s > 0 else math.inf
        self.reference = min(self.target, self._start_ohm + ramp)
        out = self.loop.update(self.reference, r_ohm, max(dt, 1e-6))
        if self.phase is HoldPhase.CATCH:
            if t_s - self._t0 < self.learn_s:
                self._catch_sum += out
                self._catch_n += 1
            else:
                out = self._end_catch(r_ohm, out)
        else:
            self._keep_sum += out
            self._keep_n += 1
            self.last_keep_duty = self._keep_sum / self._keep_n
        return out

    def _end_catch(self, r_ohm: float, out: float) -> float:
        """The catch is over: cap the loop at the learned ceiling from now on (keep)."""
        if self.ceiling_factor > 0 and self._catch_n:
            self.ceiling = min(self.max_duty, max(1.0, self.ceiling_factor * self._catch_sum / self._catch_n))
        self.phase = HoldPhase.KEEP
        self.loop.out_max = self.ceiling
        if out > self.ceiling:
            self.loop.start(self.reference, r_ohm, self.ceiling)
            out = self.ceiling
        return out


class BalanceHold:
    """Resistance hold of one wire: PI catch, then the learned balance duty.

    Parameters
    ----------
    gains : PIGains
        Catch loop: ``kp`` in PWM counts/ohm (thesis 4000), ``ki`` in
        counts/(ohm s), ``kd`` in counts s/ohm.
    max_duty : float, PWM counts
        Hard cap of the hold duty.
    learn_s : float, s
        Length of the catch.
    keep_factor : float
        Keep duty over the learned balance duty (> 1: warmer than the front).
    ramp_ohm_s : float, ohm/s
        Rate of the catch reference ramp (0: step to the target).
    balance_fraction : float
        The balance duty is the mean catch output over this last fraction of
        the catch.
    balance_weight : float
        Weight of a new catch's mean in the learned balance (1: replace it).
    first_duty : float or None, PWM counts
        Balance duty assumed before this wire has been held once (None: the
        first catch starts from the duty it takes over, usually 0).
    catch_when_warm : bool
        Run a catch (from the balance duty) on warm starts too, and update the
        balance from it.
    """

    def __init__(self, gains: PIGains, max_duty: float = 60.0, learn_s: float = 10.0,
                 keep_factor: float = 1.05, ramp_ohm_s: float = 1e-3,
                 balance_fraction: float = 0.5, balance_weight: float = 1.0,
                 first_duty: float | None = None, catch_when_warm: bool = False) -> None:
        self.gains = gains
        self.catch_when_warm = catch_when_warm
        self.max_duty = float(max_duty)
        self.learn_s = learn_s
        self.keep_factor = keep_factor
        self.ramp_ohm_s = ramp_ohm_s
        self.balance_fraction = balance_fraction
        self.balance_weight = balance_weight
        self.balance = math.nan if first_duty is None else float(first_duty)
        self.loop = PILoop(gains, direction=-1, out_min=0.0, out_max=self.max_duty)
        self.target = math.nan
        self.reference = math.nan
        self.phase = HoldPhase.CATCH
        self.keep_duty = math.nan
        self._start_ohm = math.nan
        self._t0 = math.nan
        self._t_last = math.nan
        self._sum = 0.0
        self._n = 0

    def start(self, target_ohm: float, r_ohm: float, t_s: float, current_duty: float,
              start_ohm: float | None = None, warm: bool = True) -> None:
        """Take over at ``current_duty`` counts; with ``warm`` and a learned balance, start there."""
        self.target = target_ohm
        duty = self.balance if warm and math.isfinite(self.balance) else current_duty
        self.phase = HoldPhase.CATCH
        self._start_ohm = target_ohm if start_ohm is None else min(start_ohm, target_ohm)
        self.reference = self._start_ohm
        self.loop = PILoop(self.gains, direction=-1, out_min=0.0, out_max=self.max_duty)
        self.loop.start(self.reference, r_ohm, min(duty, self.max_duty))
        self._t0 = self._t_last = t_s
        self._sum, self._n = 0.0, 0
        self.keep_duty = math.nan
        if warm and math.isfinite(self.balance) and not self.catch_when_warm:
            self.phase = HoldPhase.KEEP
            self.reference = target_ohm
            self.keep_duty = min(self.max_duty, self.keep_factor * self.balance)

    def update(self, r_ohm: float, t_s: float) -> float:
        """Duty (PWM counts, float) for filtered resistance ``r_ohm`` at device time ``t_s``."""
        t_last = self._t_last
        self._t_last = t_s
        if self.phase is _KEEP:
            return self.keep_duty
        dt = t_s - t_last if math.isfinite(t_last) else 0.0
        if not math.isfinite(r_ohm):
            return self.loop.last_output
        since = t_s - self._t0
        ramp = self.ramp_ohm_s * since if self.ramp_ohm_s > 0 else math.inf
        self.reference = min(self.target, self._start_ohm + ramp)
        out = self.loop.update(self.reference, r_ohm, max(dt, 1e-6))
        if since >= (1.0 - self.balance_fraction) * self.learn_s:
            self._sum += out
            self._n += 1
        if since >= self.learn_s:
            mean = self._sum / self._n if self._n else out
            w = self.balance_weight if math.isfinite(self.balance) else 1.0
            self.balance = mean if not math.isfinite(self.balance) else (
                self.balance + w * (mean - self.balance))
            self.keep_duty = min(self.max_duty, self.keep_factor * self.balance)
            self.phase = HoldPhase.KEEP
            self.reference = self.target
            return self.keep_duty
        return out

    @property
    def last_keep_duty(self) -> float:
        return self.keep_duty
