"""The simulated bench: SMA wires in series with a bias spring, their circuits and the sensors.

Pure and deterministic: no I/O, no wall clock; sensor noise comes from a
seeded generator. The wires' physics is :mod:`smarig.plant.kernel` (compiled
by numba when it is installed; imported when the first rig is built, so that
``smarig --help`` never pays for it); this module adds the series mechanics
and the sensors.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from smarig.errors import PlantError
from smarig.plant.params import PRESETS, RIG_PRESETS, RigParams, WireParams, preset
from smarig.plant.sensors import NoiseSource, adc_count

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RigTruth:
    """Model state, for tests and analysis checks (never seen by the host).

    Attributes
    ----------
    t_s : float, s
    temperature_c : tuple of float, °C, per wire
    xi : tuple of float, austenite fraction per wire
    r_ohm : tuple of float, tap-to-tap resistance per wire
    contraction_mm : tuple of float, mm, per wire (positive = shorter than at rest)
    displacement_mm : float, mm (sum of contractions; contraction positive)
    force_n : float, N (spring force, read by the load cell)
    """

    t_s: float
    temperature_c: tuple[float, ...]
    xi: tuple[float, ...]
    r_ohm: tuple[float, ...]
    contraction_mm: tuple[float, ...]
    displacement_mm: float
    force_n: float


class Rig:
    """SMA wires in series with the bias spring, each in its own heating circuit.

    Parameters
    ----------
    wires : list of WireParams
        One per heating channel, in channel order.
    params : RigParams
        Circuit, spring and sensor constants.
    seed : int
        Seed of the sensor noise.
    noise : bool
        Add sensor noise (quantisation by :meth:`adc` is always exact).

    Examples
    --------
    >>> rig = Rig.from_presets(["sma1", "sma2"], ambient_c=24.0, seed=1)
    >>> rig.step(0.05, [1.0, 0.0])
    >>> v1, v2, v3 = rig.taps_volts(0, mosfet_on=True)
    """

    def __init__(
        self, wires: Sequence[WireParams], params: RigParams, seed: int = 0, noise: bool = True
    ) -> None:
        if len(wires) == 0:
            raise PlantError("Rig: expected at least one WireParams, got none")
        for k, w in enumerate(wires):
            if not isinstance(w, WireParams):
                raise PlantError(f"Rig: wires[{k}]: expected WireParams, got {type(w).__name__}")
        self.wires: tuple[WireParams, ...] = tuple(wires)
        self.params = params
        self.seed = seed
        from smarig.plant import kernel  # lazy: numba is imported (and compiles) here

        self._kernel = kernel
        self._P, self._S, self._E, self._OUT = kernel.build(self.wires, params)
        self._r = [float(x) for x in self._OUT[:, kernel.O_R]]
        self._noise = NoiseSource(seed, enabled=noise)
        self.t_s = 0.0
        # Mechanics constants (docs/simulator.md, Mechanics).
        self._k = params.spring_n_per_m
        self._f0 = params.pretension_n
        self._c0 = [w.length_m / (w.area_m2 * w.youngs_m_pa) for w in self.wires]
        self._cdiff = [
            w.length_m / w.area_m2 * (1.0 / w.youngs_a_pa - 1.0 / w.youngs_m_pa) for w in self.wires
        ]
        self._duties = np.zeros(len(self.wires))
        self._disp_m = 0.0
        self._force_n = params.pretension_n
        self._update_mechanics()

    @classmethod
    def from_presets(
        cls,
        names: Sequence[str],
        ambient_c: float | None = None,
        seed: int = 0,
        noise: bool = True,
        **rig_overrides: Any,  # RigParams fields of several types; replace checks the names
    ) -> Rig:
        """Build a rig from preset names, e.g. ``["sma1", "sma2"]``.

        ``ambient_c`` (°C) replaces every wire's ambient when given; the rig
        parameters are those of the first preset (``RIG_PRESETS``) with
        ``rig_overrides`` applied.
        """
        if len(names) == 0:
            raise PlantError("Rig.from_presets: expected at least one preset name, got none")
        over = {} if ambient_c is None else {"ambient_c": float(ambient_c)}
        wires = [preset(n, **over) for n in names]
        base = RIG_PRESETS.get(names[0], RigParams())
        try:
            params = replace(base, **rig_overrides)
        except TypeError as exc:
            raise PlantError(f"Rig.from_presets: bad RigParams override: {exc}") from None
        return cls(wires, params, seed=seed, noise=noise)

    @property
    def n_wires(self) -> int:
        return len(self.wires)

    # ------------------------------------------------------------------
    def step(self, dt_s: float, duties: Sequence[float]) -> None:
        """Advance ``dt_s`` seconds with each wire's MOSFET on for fraction ``duties[k]`` of it.

        Parameters
        ----------
        dt_s : float, s
            Positive step (any size; internally split into steps of at most
            ``RigParams.max_substep_s``).
        duties : sequence of float in [0, 1]
            Mean on-fraction per wire (values outside are clipped).
        """
        if not dt_s > 0.0 or dt_s == math.inf:
            raise PlantError(f"Rig.step: dt_s: expected a positive finite time in s, got {dt_s!r}")
        n = len(self.wires)
        if len(duties) != n:
            raise PlantError(f"Rig.step: duties: expected {n} values, got {len(duties)}")
        buf = self._duties
        for k in range(n):
            d = float(duties[k])
            if d != d:
                raise PlantError(
                    f"Rig.step: duties: expected numbers in [0, 1], got {list(duties)}"
                )
            buf[k] = d
        self._kernel.step_wires(self._P, self._S, self._E, self._OUT, dt_s, buf)
        self.t_s += dt_s
        self._update_mechanics()

    def step_repeat(self, dt_s: float, duties: Sequence[float], steps: int) -> None:
        """``steps`` calls of :meth:`step` with the same ``dt_s`` and ``duties``, the time
        loop in compiled code (:func:`smarig.plant.kernel.run_wires`): the same numbers
        to the last bit, without the Python call per step."""
        if steps <= 0:
            return
        self.step(dt_s, duties)  # checks the arguments; the first step
        if steps == 1:
            return
        k = self._kernel
        rows = np.tile(self._duties, (steps - 1, 1))
        k.run_wires(self._P, self._S, self._E, self._OUT, dt_s, rows, 0,
                    np.zeros((0, len(self.wires), self._OUT.shape[1])))
        for _ in range(steps - 1):
            self.t_s += dt_s
        self._update_mechanics()

    def _update_mechanics(self) -> None:
        out = self._OUT
        su = 0.0
        sc = 0.0
        sdc = 0.0
        rs = self._r
        for k in range(len(rs)):
            row = out[k]
            rs[k] = float(row[0])
            xi = float(row[2])
            su += float(row[3])
            cd = self._cdiff[k]
            sc += self._c0[k] + cd * xi
            sdc += cd * xi
        d = (su - self._f0 * sdc) / (1.0 + self._k * sc)
        self._disp_m = d
        self._force_n = self._f0 + self._k * d

    # ------------------------------------------------------------------
    def taps_volts(self, k: int, mosfet_on: bool) -> tuple[float, float, float]:
        """Analog (v1, v2, v3) at wire ``k``'s ADC pins, V, with noise.

        With the MOSFET on: v1 = supply, v2 = v1 - I R_wire, v3 = I R_ds(on);
        with it off all three sit at the supply.
        """
        if not 0 <= k < len(self._r):
            raise PlantError(f"Rig.taps_volts: k: expected 0..{len(self._r) - 1}, got {k}")
        p = self.params
        s = p.tap_noise_v
        nz = self._noise
        if mosfet_on:
            r = self._r[k]
            i = p.supply_v / (r + p.r_shunt_ohm + p.r_ds_on_ohm + p.r_series_ohm)
            v1 = p.supply_v - i * p.r_series_ohm
            v3 = i * p.r_ds_on_ohm
            v2 = v3 + i * p.r_shunt_ohm
        else:
            v1 = v2 = v3 = p.supply_v
        return v1 + s * nz.draw(), v2 + s * nz.draw(), v3 + s * nz.draw()

    def displacement_volts(self) -> float:
        """Laser output at its ADC pin, V: laser_zero_v + D / laser_mm_per_v, noisy, clipped to 0..3 V."""
        p = self.params
        v = (
            p.laser_zero_v
            + self._disp_m * 1e3 / p.laser_mm_per_v
            + p.laser_noise_v * self._noise.draw()
        )
        return p.laser_min_v if v < p.laser_min_v else (p.laser_max_v if v > p.laser_max_v else v)

    def load_volts(self) -> float:
        """Load-cell amplifier output, V: load_zero_v + F / load_n_per_v, noisy, clipped to 0..vref."""
        p = self.params
        v = p.load_zero_v + self._force_n / p.load_n_per_v + p.load_noise_v * self._noise.draw()
        return 0.0 if v < 0.0 else (p.adc_vref_v if v > p.adc_vref_v else v)

    def adc(self, volts: float) -> int:
        """10-bit ADC count of ``volts`` on the 5 V reference (rounded, clipped to 0..1023)."""
        return adc_count(self.params, volts)

    @property
    def displacement_mm(self) -> float:
        """Noise-free output displacement, mm (contraction positive)."""
        return self._disp_m * 1e3

    def truth(self) -> RigTruth:
        """Snapshot of the model state."""
        f0 = self._f0
        df = self._force_n - f0
        contr = []
        out = self._OUT
        xis = out[:, 2].tolist()  # the floats float(out[k, 2]) gives, in one call
        us = out[:, 3].tolist()
        for k in range(len(self.wires)):
            c0, cd = self._c0[k], self._cdiff[k]
            xi = xis[k]
            u = us[k]
            contr.append((u - df * (c0 + cd * xi) - f0 * cd * xi) * 1e3)
        return RigTruth(
            t_s=self.t_s,
            temperature_c=tuple(out[:, 1].tolist()),
            xi=tuple(xis),
            r_ohm=tuple(self._r),
            contraction_mm=tuple(contr),
            displacement_mm=self._disp_m * 1e3,
            force_n=self._force_n,
        )

    def node_temperatures(self, k: int) -> np.ndarray:
        """Wire ``k``'s node temperatures (°C), first to last (model truth)."""
        nn = self.wires[k].n_nodes
        return self._S[k, :nn, 0].copy()

    def node_fractions(self, k: int) -> np.ndarray:
        """Wire ``k``'s node austenite fractions (model truth)."""
        nn = self.wires[k].n_nodes
        return self._S[k, :nn, 1].copy()

    def end_temperatures(self, k: int) -> tuple[float, float]:
        """Wire ``k``'s end-node temperatures, °C (the ambient-free lumped wire has none: ambient)."""
        return float(self._E[k, 0]), float(self._E[k, 1])


__all__ = ["Rig", "RigTruth", "PRESETS"]
