"""Raw ADC counts to volts, ohm, mm and N (thesis eq. 3-1 for resistance)."""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Below this current-sense voltage (v2 - v3) no current flows through the
#: wire (MOSFET off), and eq. 3-1 is 0/0: the resistance is reported as nan.
MIN_SENSE_V = 0.05


@dataclass(frozen=True, slots=True)
class WireCalibration:
    """Per-wire constants.

    Parameters
    ----------
    name : str
        Wire name used in records (e.g. ``sma1``).
    r_shunt_ohm : float, ohm
        Current-sense shunt in the wire's circuit (thesis: 1.1 ohm).
    """

    name: str
    r_shunt_ohm: float = 1.1


@dataclass(frozen=True, slots=True)
class Calibration:
    """Constants that turn a frame's counts into physical units.

    Parameters
    ----------
    wires : tuple of WireCalibration
    vref_v : float, V
        ADC reference (5 V on the Mega); volts = vref_v * count / adc_max.
    adc_max : int
        Full-scale count (1023, as the thesis's host converted).
    disp_mm_per_v : float, mm/V
        Laser displacement sensor gain (1 mm/V).
    load_n_per_v : float, N/V
        Load-cell amplifier gain.
    load_zero_v : float, V
        Amplifier output at zero force.
    """

    wires: tuple[WireCalibration, ...]
    vref_v: float = 5.0
    adc_max: int = 1023
    disp_mm_per_v: float = 1.0
    load_n_per_v: float = 2.0
    load_zero_v: float = 0.25

    def volts(self, count: int) -> float:
        """ADC count to volts."""
        return self.vref_v * count / self.adc_max

    @staticmethod
    def resistance(v1: float, v2: float, v3: float, r_shunt_ohm: float) -> float:
        """Wire resistance by thesis eq. 3-1, ``R_shunt (v1 - v2) / (v2 - v3)``.

        Returns nan when no current flows (``v2 - v3`` below
        :data:`MIN_SENSE_V`), where the formula is undefined.
        """
        sense = v2 - v3
        if sense < MIN_SENSE_V:
            return math.nan
        return r_shunt_ohm * (v1 - v2) / sense

    def displacement_mm(self, count: int, zero_v: float) -> float:
        """Displacement (mm, contraction positive) relative to ``zero_v``."""
        return (self.volts(count) - zero_v) * self.disp_mm_per_v

    def force_n(self, count: int) -> float:
        """Load-cell force in N."""
        return (self.volts(count) - self.load_zero_v) * self.load_n_per_v
