"""Balance hold: the PRFC resistance hold that ends in the duty that balances the wire's loss.

Why not a resistance loop for the whole hold (docs/prfc.md, "The resistance
hold"): at the transformation front, the filtered resistance of a held wire
is V-shaped in temperature. Cooling past the front re-transforms the wire and
raises R by 0.9-1.5 mOhm per percent of stroke; warming off the front freezes
the phase fraction and raises R too, by the metal's own temperature
coefficient (0.5 mOhm/K for the simulated SMA1, 1.2 mOhm/K for SMA2), against
a filtered-R noise of about 2 mOhm RMS. A signed loop on R is therefore right
on one side of the front only, and the heat that holds the wire must be found
otherwise: a contracted wire whose phase fraction is frozen stays at a fixed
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
``balance_weight``; on sim:// that let the catch's positive feedback off the
front push SMA2 to the duty cap by its third cycle, so the PRFC recipe does
not use it. Either way the learned value does not compound from cycle to
cycle (which the previous hold's warm start from its keep duty did: 20 -> 45
counts over five SMA1 cycles on sim://).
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
        dt = t_s - self._t_last if math.isfinite(self._t_last) else 0.0
        self._t_last = t_s
        if self.phase is _KEEP:
            return self.keep_duty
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
