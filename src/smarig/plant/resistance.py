"""Effective tap-to-tap resistance R(T, xi) of a wire (the thesis gives no model).

    R = xi R_A(T) + (1 - xi) R_M(T),   R_X(T) = r_x + slope_x (T - r_ref)

Both branches are linear in temperature; R_M lies above R_A at the same
temperature (the effective drop on contraction includes the wire getting
shorter and thicker). The value includes leads and contacts (1.35-1.6 ohm on
the thesis's rig). The preset constants are calibrated so that a major binary
loop passes through the corner resistances R_mf, R_as, R_af, R_ms of the
digest's section 4 (docs/simulator.md).
"""

from __future__ import annotations

from smarig.plant.params import WireParams


def resistance_ohm(wire: WireParams, t_c: float, xi: float) -> float:
    """R(T, xi), ohm."""
    dt = t_c - wire.r_ref_c
    r_m = wire.r_m_ohm + wire.r_m_slope_ohm_k * dt
    r_a = wire.r_a_ohm + wire.r_a_slope_ohm_k * dt
    return xi * r_a + (1.0 - xi) * r_m
