"""A small stand-in plant with the Rig's methods: records every step for exact checks."""

from __future__ import annotations

from collections.abc import Sequence


class FakePlant:
    """First-order thermal wires with linear resistance and no noise.

    ``steps`` lists every ``(dt_s, duties)`` the firmware passed, so tests can
    check the duty folding (pulse on-time) exactly.
    """

    def __init__(self, n_wires: int = 2, ambient_c: float = 24.0) -> None:
        self._n = n_wires
        self.ambient_c = ambient_c
        self.temp_c = [ambient_c] * n_wires
        self.t_s = 0.0
        self.steps: list[tuple[float, tuple[float, ...]]] = []
        self.tap_reads = 0

    @property
    def n_wires(self) -> int:
        return self._n

    def step(self, dt_s: float, duties: Sequence[float]) -> None:
        assert dt_s > 0 and len(duties) == self._n
        assert all(0.0 <= d <= 1.0 for d in duties)
        self.steps.append((dt_s, tuple(duties)))
        for k, d in enumerate(duties):
            # 20 W/K-ish heating, 10 s time constant
            self.temp_c[k] += dt_s * (200.0 * d - (self.temp_c[k] - self.ambient_c) / 10.0)
        self.t_s += dt_s

    def r_ohm(self, k: int) -> float:
        return 1.5 + 0.001 * (self.temp_c[k] - self.ambient_c)

    def taps_volts(self, k: int, mosfet_on: bool) -> tuple[float, float, float]:
        self.tap_reads += 1
        if not mosfet_on:
            return 5.0, 5.0, 5.0
        i = 5.0 / (self.r_ohm(k) + 1.1 + 0.08)
        return 5.0, 5.0 - i * self.r_ohm(k), i * 0.08

    def displacement_volts(self) -> float:
        return 0.5

    def load_volts(self) -> float:
        return 1.9

    def adc(self, volts: float) -> int:
        return max(0, min(1023, round(volts * 1023 / 5.0)))
