"""Binary (on-off) heating, thesis chapter 3: full heating for a set time, then off."""

from __future__ import annotations

from dataclasses import dataclass

from smarig.control.base import Output, Sample, volts_to_duty
from smarig.types import SUPPLY_V


@dataclass(frozen=True, slots=True)
class BinaryPlan:
    """Heating programme of one wire.

    Parameters
    ----------
    heat_start_s : float, s
        First heating start, device time since the run's first frame.
    heat_s : float, s
        Heating time of each pulse.
    volts : float, V
        Heating voltage (PWM average of the 5 V supply, eq. 4-7).
    period_s : float or None, s
        Time from one heating start to the next; None for a single pulse.
    cycles : int
        Number of pulses.
    """

    heat_start_s: float
    heat_s: float
    volts: float = SUPPLY_V
    period_s: float | None = None
    cycles: int = 1

    def pulse_index(self, t_s: float) -> int | None:
        """Index of the pulse heating at ``t_s``, or None."""
        if t_s < self.heat_start_s:
            return None
        if self.period_s:
            k = int((t_s - self.heat_start_s) // self.period_s)
            start = self.heat_start_s + k * self.period_s
        else:
            k, start = 0, self.heat_start_s
        if k >= self.cycles:
            return None
        return k if t_s < start + self.heat_s else None

    @property
    def end_s(self) -> float:
        """End of the last heating pulse."""
        last = self.heat_start_s + (self.cycles - 1) * (self.period_s or 0.0)
        return last + self.heat_s


class BinaryController:
    """Heats each wire by its :class:`BinaryPlan`; wires without a plan stay off.

    States per wire: ``wait`` (before the first pulse), ``heating``,
    ``cooling`` (after a pulse).
    """

    def __init__(self, plans: tuple[BinaryPlan | None, ...]) -> None:
        self.plans = plans
        self.n_wires = len(plans)
        self._duty = tuple(volts_to_duty(p.volts) if p else 0 for p in plans)
        self._heating = [False] * self.n_wires
        self._events: list[dict] = []

    def update(self, sample: Sample) -> Output:
        duties = []
        states = []
        for k, plan in enumerate(self.plans):
            if plan is None:
                duties.append(0)
                states.append("off")
                continue
            on = plan.pulse_index(sample.t_s) is not None
            if on != self._heating[k]:
                self._events.append(
                    {"wire": k, "kind": "heat_on" if on else "heat_off", "t_s": sample.t_s}
                )
                self._heating[k] = on
            duties.append(self._duty[k] if on else 0)
            if on:
                states.append("heating")
            elif sample.t_s < plan.heat_start_s:
                states.append("wait")
            else:
                states.append("cooling")
        any_heat = any(self._heating)
        return Output(
            duties=tuple(duties),
            states=tuple(states),
            state="heating" if any_heat else "idle",
            r_ref_ohm=(None,) * self.n_wires,
        )

    def events(self) -> list[dict]:
        return list(self._events)
