"""Sensors: 10-bit ADC, seeded noise, laser displacement meter, load cell."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from smarig.plant.params import RigParams


class TapSource(Protocol):
    """What :func:`tap_counts` reads: a plant's analog taps and its ADC (a :class:`Rig`)."""

    def taps_volts(self, k: int, mosfet_on: bool) -> tuple[float, float, float]: ...

    def adc(self, volts: float) -> int: ...


def tap_counts(plant: TapSource, k: int, mosfet_on: bool) -> tuple[int, int, int]:
    """Wire ``k``'s taps (v1, v2, v3) as the firmware reads them, counts.

    Each tap is converted three times (three reads of ``plant.taps_volts``, in that
    order, so a seeded plant draws its noise as the firmware's reads do) and the
    frame carries the rounded mean of the three counts, ``(sum + 1) // 3``.
    """
    a = plant.taps_volts(k, mosfet_on)
    b = plant.taps_volts(k, mosfet_on)
    c = plant.taps_volts(k, mosfet_on)
    adc = plant.adc
    return (
        (adc(a[0]) + adc(b[0]) + adc(c[0]) + 1) // 3,
        (adc(a[1]) + adc(b[1]) + adc(c[1]) + 1) // 3,
        (adc(a[2]) + adc(b[2]) + adc(c[2]) + 1) // 3,
    )


class NoiseSource:
    """Standard normal draws from a seeded generator, served from a block for speed.

    Parameters
    ----------
    seed : int
        Seed of the ``numpy.random.Generator`` (same seed, same sequence).
    enabled : bool
        If False every draw is 0.0.
    block : int
        Draws generated at a time.
    """

    __slots__ = ("_rng", "_buf", "_i", "_block", "enabled")

    def __init__(self, seed: int, enabled: bool = True, block: int = 8192) -> None:
        self._rng = np.random.default_rng(seed)
        self._block = block
        self._buf: list[float] = []
        self._i = 0
        self.enabled = enabled

    def draw(self) -> float:
        """One N(0, 1) sample (0.0 when disabled)."""
        if not self.enabled:
            return 0.0
        if self._i >= len(self._buf):
            self._buf = self._rng.standard_normal(self._block).tolist()
            self._i = 0
        v = self._buf[self._i]
        self._i += 1
        return v


def adc_count(rig: RigParams, volts: float) -> int:
    """10-bit count of ``volts`` on the ADC reference, rounded and clipped to 0..1023."""
    top = rig.adc_max_count
    c = int(round(volts * top / rig.adc_vref_v))
    return 0 if c < 0 else (top if c > top else c)


def laser_volts(rig: RigParams, displacement_mm: float) -> float:
    """Noise-free laser output at the ADC pin, V (clipped to the meter's window)."""
    v = rig.laser_zero_v + displacement_mm / rig.laser_mm_per_v
    return min(max(v, rig.laser_min_v), rig.laser_max_v)


def load_volts(rig: RigParams, force_n: float) -> float:
    """Noise-free load-cell amplifier output, V (clipped to 0..ADC reference)."""
    v = rig.load_zero_v + force_n / rig.load_n_per_v
    return min(max(v, 0.0), rig.adc_vref_v)
