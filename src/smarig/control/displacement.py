"""Traditional displacement PI (thesis eq. 5-1): one loop, the same duty on every wire.

The wires act as one wire of their summed length (280 mm for SMA1 + SMA2): the
loop compares the measured total displacement with the reference and drives
every wire with the same PWM duty. It is the baseline PRDFC is compared with.
"""

from __future__ import annotations

import math

from smarig.control.base import Output, Sample
from smarig.control.pi import PIGains, PILoop
from smarig.control.references import Reference


class DisplacementController:
    """Displacement PI on the total displacement, one duty for all wires.

    Parameters
    ----------
    reference : Reference
        Displacement reference, mm against device time.
    gains : PIGains
        ``kp`` in PWM counts per mm (thesis 1000), ``ki`` in counts per
        (mm s), ``kd`` in counts s per mm.
    n_wires : int
    driven : tuple of bool or None
        Wires the loop drives (default all); the others stay off.
    cool_s : float, s
        How long the run goes on after the reference's end, every wire off (the
        cooling is recorded, the loop does not chase the few hundredths of a mm
        the wires end below their start).
    """

    def __init__(self, reference: Reference, gains: PIGains, n_wires: int,
                 driven: tuple[bool, ...] | None = None, cool_s: float = 60.0) -> None:
        self.reference = reference
        self.n_wires = n_wires
        self.driven = driven or (True,) * n_wires
        self.loop = PILoop(gains, direction=1)
        self.cool_s = cool_s
        self._t_last = math.nan

    def update(self, sample: Sample) -> Output:
        t = sample.t_s
        ref = self.reference(t)
        dt = t - self._t_last if math.isfinite(self._t_last) else 1e-6
        self._t_last = t
        active = self.reference.start_s <= t < self.reference.end_s
        u = self.loop.update(ref, sample.disp_mm, max(dt, 1e-6)) if active else 0.0
        d = int(round(u))
        duties = tuple(d if drv else 0 for drv in self.driven)
        states = tuple(("tracking" if d else "cooling") if drv else "off" for drv in self.driven)
        done = t >= self.reference.end_s + self.cool_s
        return Output(duties, states, "tracking" if t <= self.reference.end_s else "cooling",
                      (None,) * self.n_wires, ref, done)

    def events(self) -> list[dict]:
        return []
