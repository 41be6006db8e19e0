"""Wires in series with the bias spring (digest section 1).

Each wire k has a free contraction (transformation stroke minus thermal
expansion, relative to its cold rest length at ambient)

    u_k = stroke xi_k - L (alpha_M (1 - xi_k) + alpha_A xi_k) (T_k - T_amb)

and a compliance c_k = L / (A E_k), 1/E_k = xi_k/E_A + (1 - xi_k)/E_M. With
the spring force F = F0 + k D and D the output displacement (contraction
positive, 0 at rest at the pretension F0):

    D = [sum u_k - F0 sum (c_k - c_k0)] / (1 + k sum c_k)

c_k0 is the rest (martensite) compliance: the wire stiffening as it turns to
austenite adds a little stroke under the pretension. The load cell at the
fixed end reads F.
"""

from __future__ import annotations

from collections.abc import Sequence

from smarig.plant.params import RigParams, WireParams


def free_contraction_m(wire: WireParams, t_c: float, xi: float) -> float:
    """u_k, m."""
    alpha = wire.alpha_m_per_k * (1.0 - xi) + wire.alpha_a_per_k * xi
    return wire.stroke_m * xi - wire.length_m * alpha * (t_c - wire.ambient_c)


def compliance_m_per_n(wire: WireParams, xi: float) -> float:
    """c_k, m/N."""
    inv_e = xi / wire.youngs_a_pa + (1.0 - xi) / wire.youngs_m_pa
    return wire.length_m * inv_e / wire.area_m2


def series_output(
    rig: RigParams,
    wires: Sequence[WireParams],
    temps_c: Sequence[float],
    xis: Sequence[float],
) -> tuple[float, float, tuple[float, ...]]:
    """(displacement m, spring force N, per-wire contraction m) of wires in series."""
    us = [free_contraction_m(w, t, x) for w, t, x in zip(wires, temps_c, xis, strict=True)]
    cs = [compliance_m_per_n(w, x) for w, x in zip(wires, xis, strict=True)]
    c0 = [compliance_m_per_n(w, 0.0) for w in wires]
    f0, k = rig.pretension_n, rig.spring_n_per_m
    d = (sum(us) - f0 * (sum(cs) - sum(c0))) / (1.0 + k * sum(cs))
    force = f0 + k * d
    contractions = tuple(
        u - (force - f0) * c - f0 * (c - ci) for u, c, ci in zip(us, cs, c0, strict=True)
    )
    return d, force, contractions
