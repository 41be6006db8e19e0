"""PI(D) loop on top of simple-pid, with bumpless hand-over and explicit dt.

simple-pid (``simple_pid.PID``) does the arithmetic; this wrapper adds what
the SMA loops need: a direction (resistance hold heats more when R is *above*
its reference), explicit device-time ``dt`` (never the wall clock),
conditional integration (the integral does not grow while the output is
saturated in the direction of the error: clamping anti-windup), and a
bumpless hand-over that starts the loop from the actuator's current duty.
"""

from __future__ import annotations

from dataclasses import dataclass

from simple_pid import PID

from smarig.types import PWM_MAX


@dataclass(frozen=True, slots=True)
class PIGains:
    """Gains of a PI(D) loop.

    Parameters
    ----------
    kp : float
        Proportional gain, PWM counts per unit of error (counts/ohm for a
        resistance loop, counts/mm for a displacement loop).
    ki : float
        Integral gain, counts per (unit of error x second).
    kd : float
        Derivative gain, counts per (unit of error / second). The thesis uses 0.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0


class PILoop:
    """One PI(D) loop producing a PWM duty.

    Parameters
    ----------
    gains : PIGains
    direction : +1 or -1
        +1: output grows when the measurement is below the reference
        (displacement: heat to contract). -1: output grows when the
        measurement is above the reference (resistance hold: R falls as the
        wire heats, thesis section 5).
    out_min, out_max : float, PWM counts
    """

    def __init__(
        self, gains: PIGains, direction: int = 1, out_min: float = 0.0, out_max: float = PWM_MAX
    ) -> None:
        if direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {direction}")
        self.gains = gains
        self.direction = direction
        self.out_min = out_min
        self.out_max = out_max
        self._pid = PID(
            gains.kp,
            0.0,  # integral handled here (conditional integration)
            gains.kd,
            setpoint=0.0,
            sample_time=None,
            output_limits=(None, None),
            time_fn=lambda: 0.0,
        )
        self._integral = 0.0
        self.last_output = 0.0

    def error(self, reference: float, measurement: float) -> float:
        return self.direction * (reference - measurement)

    def start(self, reference: float, measurement: float, current_output: float) -> None:
        """Bumpless hand-over: the next output equals ``current_output`` if the
        error does not change (integral preloaded with output minus P term)."""
        self._pid.reset()
        e = self.error(reference, measurement)
        self._integral = min(self.out_max, max(self.out_min, current_output - self.gains.kp * e))
        self.last_output = current_output

    def update(self, reference: float, measurement: float, dt: float) -> float:
        """One step; returns the duty (float, clamped to the output range)."""
        e = self.error(reference, measurement)
        # simple-pid computes P and D on the error signal (setpoint 0, input -e).
        pd = float(self._pid(-e, dt=dt) or 0.0)
        candidate = pd + self._integral + self.gains.ki * e * dt
        saturated_high = candidate > self.out_max and e > 0
        saturated_low = candidate < self.out_min and e < 0
        if not (saturated_high or saturated_low):
            self._integral += self.gains.ki * e * dt
        out = min(self.out_max, max(self.out_min, pd + self._integral))
        self.last_output = out
        return out

    @property
    def integral(self) -> float:
        return self._integral
