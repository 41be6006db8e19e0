"""Open-loop duty waveforms (thesis chapter 6 identification experiment)."""

from __future__ import annotations

from smarig.control.base import Output, Sample, volts_to_duty
from smarig.control.waveform import Waveform
from smarig.types import SUPPLY_V


class ProfileController:
    """Drives each wire with a heating-voltage waveform; wires without one stay off.

    Parameters
    ----------
    waveforms : tuple of Waveform or None, V against device time in s
    supply_v : float, V
        Supply voltage used to turn volts into PWM counts (eq. 4-7).
    """

    def __init__(self, waveforms: tuple[Waveform | None, ...], supply_v: float = SUPPLY_V) -> None:
        self.waveforms = waveforms
        self.n_wires = len(waveforms)
        self.supply_v = supply_v
        self._end_s = max((w.end_s for w in waveforms if w), default=0.0)

    def update(self, sample: Sample) -> Output:
        duties = []
        states = []
        for w in self.waveforms:
            if w is None:
                duties.append(0)
                states.append("off")
                continue
            d = volts_to_duty(w(sample.t_s), self.supply_v)
            duties.append(d)
            states.append("heating" if d else "off")
        return Output(
            duties=tuple(duties),
            states=tuple(states),
            state="profile" if sample.t_s <= self._end_s else "done",
            r_ref_ohm=(None,) * self.n_wires,
        )

    def events(self) -> list[dict]:
        return []
