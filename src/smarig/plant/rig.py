"""The simulated bench: SMA wires in series with a bias spring, their circuits and the sensors.

Pure and deterministic: no I/O, no wall clock; sensor noise comes from a
seeded generator. The per-wire step is written in plain floats (one or two
wires step far faster that way than with numpy); :mod:`smarig.plant.batch`
is the vectorised form of the same equations, and the tests hold them to
agreement.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from smarig.errors import PlantError
from smarig.plant.kinetics import PhaseState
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


class WireSim:
    """Thermal, kinetic and resistance state of one wire in its circuit (plain floats).

    Parameters
    ----------
    wire : WireParams
    rig : RigParams
    t_c : float or None, °C
        Initial temperature (ambient by default).
    """

    __slots__ = (
        "wire",
        "phase",
        "t_c",
        "r_ohm",
        "_v",
        "_rs",
        "_amb",
        "_h0",
        "_hs",
        "_hmin",
        "_area",
        "_cap",
        "_lm",
        "_rm",
        "_sm",
        "_ra",
        "_sa",
        "_rref",
        "_sub",
        "_rlead",
    )

    def __init__(self, wire: WireParams, rig: RigParams, t_c: float | None = None) -> None:
        self.wire = wire
        t0 = wire.ambient_c if t_c is None else t_c
        self.phase = PhaseState(wire, t0, wire.xi0)
        self.t_c = t0
        self._v = rig.supply_v
        self._rs = rig.r_shunt_ohm + rig.r_ds_on_ohm + rig.r_series_ohm
        self._amb = wire.ambient_c
        self._h0 = wire.h0_w_m2k
        self._hs = wire.h_slope_w_m2k2
        self._hmin = 0.5 * wire.h0_w_m2k
        self._area = wire.surface_m2
        self._cap = wire.heat_capacity_j_k
        self._lm = wire.latent_heat_j_kg * wire.mass_kg
        self._rm, self._sm = wire.r_m_ohm, wire.r_m_slope_ohm_k
        self._ra, self._sa = wire.r_a_ohm, wire.r_a_slope_ohm_k
        self._rref = wire.r_ref_c
        self._sub = rig.max_substep_s
        self._rlead = wire.r_lead_ohm
        self.r_ohm = self._resistance(t0, self.phase.xi)

    def _resistance(self, t: float, xi: float) -> float:
        d = t - self._rref
        return xi * (self._ra + self._sa * d) + (1.0 - xi) * (self._rm + self._sm * d)

    @property
    def xi(self) -> float:
        return self.phase.xi

    def advance(self, dt_s: float, duty: float) -> None:
        """Integrate ``dt_s`` seconds at MOSFET on-fraction ``duty``.

        Explicit Euler on the enthalpy H = C T + L m xi: the step's heat ``e``
        is split between sensible and latent heat by solving
        ``C (T1 - T) + L m (xi(T1) - xi) = e`` for T1 along the current branch
        (:func:`_enthalpy_root`). Solving it, rather than using a secant heat
        capacity, keeps the result independent of how a sample is cut into
        steps (a 1.1 ms measurement pulse followed by 48.9 ms of cooling gives
        the same trace as the mean duty over 50 ms).
        """
        n = 1 if dt_s <= self._sub else int(math.ceil(dt_s / self._sub))
        h = dt_s / n
        phase = self.phase
        cap, lm = self._cap, self._lm
        for _ in range(n):
            t = self.t_c
            r = self.r_ohm
            i = self._v / (r + self._rs)
            p = duty * i * i * (r - self._rlead)
            dtk = t - self._amb
            hc = self._h0 + self._hs * dtk
            if hc < self._hmin:
                hc = self._hmin
            e = h * (p - hc * self._area * dtk)
            t1 = t + e / cap
            if lm > 0.0 and t1 != t:
                heating = t1 > t
                if not heating:
                    phase.begin_cooling()
                t1 = _enthalpy_root(phase, t, t1, e, cap, lm, heating)
            xi = phase.update(t1)
            self.t_c = t1
            self.r_ohm = self._resistance(t1, xi)


#: Regula-falsi refinements of the latent-heat split after the secant first
#: guess (both kernels). Two bring the energy residual of a step that starts a
#: branch (just after a measurement pulse) well under 1e-3 of the step's heat.
MAX_REFINE = 2


def _enthalpy_root(
    phase: PhaseState, t: float, t1: float, e: float, cap: float, lm: float, heating: bool
) -> float:
    """Temperature T1 with ``cap (T1 - t) + lm (xi(T1) - xi) = e`` on the current branch.

    ``xi(T)`` (:meth:`PhaseState.branch_fraction`) is non-decreasing in T on
    both heating and cooling branches, so the left side is strictly
    increasing and the root lies between ``t`` (no sensible heat) and the
    trial ``t1`` (no latent heat). The first guess is the secant heat
    capacity ``cap + lm dxi/dT`` over the trial step (exact where the branch
    is straight); where its energy residual exceeds 1e-4 of the step's heat
    (the branch bends or starts inside the step, e.g. just after a 1.1 ms
    measurement pulse), Illinois regula falsi refines it. The batch kernel
    runs the same iterations.
    """
    xi0 = phase.xi
    branch = phase.branch_fraction
    dx = branch(t1, heating) - xi0
    span = t1 - t
    sl = dx / span if (dx > 0.0 and span != 0.0) else 0.0
    c = t + e / (cap + lm * sl)
    gc = cap * (c - t) + lm * (branch(c, heating) - xi0) - e
    tol = 1e-4 * (abs(e) + 1e-12)
    g1 = cap * span + lm * dx - e
    if not (abs(gc) > tol and abs(g1) > tol and e != 0.0 and (g1 > 0.0) == (e > 0.0)):
        return c
    a, ga = t, -e  # at T = t the branch gives xi0
    b, gb = t1, g1
    side = 0
    for k in range(MAX_REFINE):
        if (gc > 0.0) == (gb > 0.0):
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
        c = (a * gb - b * ga) / (gb - ga)
        if k == MAX_REFINE - 1:
            break  # the residual of the last iterate is not needed
        gc = cap * (c - t) + lm * (branch(c, heating) - xi0) - e
        if abs(gc) <= tol or abs(b - a) < 1e-9:
            break
    return c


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
        self._sims = [WireSim(w, params) for w in self.wires]
        self._noise = NoiseSource(seed, enabled=noise)
        self.t_s = 0.0
        # Mechanics constants (see smarig.plant.mechanics; inlined here for speed).
        self._k = params.spring_n_per_m
        self._f0 = params.pretension_n
        self._c0 = [w.length_m / (w.area_m2 * w.youngs_m_pa) for w in self.wires]
        self._cdiff = [
            w.length_m / w.area_m2 * (1.0 / w.youngs_a_pa - 1.0 / w.youngs_m_pa) for w in self.wires
        ]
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
        **rig_overrides: float,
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
            params = replace(base, **rig_overrides)  # type: ignore[arg-type]  # names checked by replace
        except TypeError as exc:
            raise PlantError(f"Rig.from_presets: bad RigParams override: {exc}") from None
        return cls(wires, params, seed=seed, noise=noise)

    @property
    def n_wires(self) -> int:
        return len(self._sims)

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
        sims = self._sims
        if len(duties) != len(sims):
            raise PlantError(f"Rig.step: duties: expected {len(sims)} values, got {len(duties)}")
        for sim, d in zip(sims, duties, strict=True):
            d = float(d)
            if d != d:
                raise PlantError(
                    f"Rig.step: duties: expected numbers in [0, 1], got {list(duties)}"
                )
            sim.advance(dt_s, 0.0 if d < 0.0 else (1.0 if d > 1.0 else d))
        self.t_s += dt_s
        self._update_mechanics()

    def _update_mechanics(self) -> None:
        su = 0.0
        sc = 0.0
        sdc = 0.0
        for sim, c0, cd in zip(self._sims, self._c0, self._cdiff, strict=True):
            w = sim.wire
            xi = sim.phase.xi
            alpha = w.alpha_m_per_k * (1.0 - xi) + w.alpha_a_per_k * xi
            su += w.stroke_m * xi - w.length_m * alpha * (sim.t_c - w.ambient_c)
            sc += c0 + cd * xi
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
        if not 0 <= k < len(self._sims):
            raise PlantError(f"Rig.taps_volts: k: expected 0..{len(self._sims) - 1}, got {k}")
        p = self.params
        s = p.tap_noise_v
        nz = self._noise
        if mosfet_on:
            r = self._sims[k].r_ohm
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
        for sim, c0, cd in zip(self._sims, self._c0, self._cdiff, strict=True):
            w = sim.wire
            xi = sim.phase.xi
            alpha = w.alpha_m_per_k * (1.0 - xi) + w.alpha_a_per_k * xi
            u = w.stroke_m * xi - w.length_m * alpha * (sim.t_c - w.ambient_c)
            contr.append((u - df * (c0 + cd * xi) - f0 * cd * xi) * 1e3)
        return RigTruth(
            t_s=self.t_s,
            temperature_c=tuple(s.t_c for s in self._sims),
            xi=tuple(s.phase.xi for s in self._sims),
            r_ohm=tuple(s.r_ohm for s in self._sims),
            contraction_mm=tuple(contr),
            displacement_mm=self._disp_m * 1e3,
            force_n=self._force_n,
        )


__all__ = ["Rig", "RigTruth", "WireSim", "PRESETS"]
