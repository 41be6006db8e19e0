"""The lumped wire of eq. 6-1 in plain Python floats: the test oracle of the compiled kernel.

This is the plant's step as it was before the kernel (:mod:`smarig.plant.kernel`)
took over: one temperature per wire, explicit Euler on the enthalpy with the
latent-heat split solved per step. The kernel with ``n_nodes = 1`` and no end
nodes (the ``lumped`` preset) must reproduce it (tests/plant/test_kernel.py);
nothing in production calls it.
"""

from __future__ import annotations

import math

from smarig.plant.kinetics import PhaseState
from smarig.plant.params import RigParams, WireParams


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
