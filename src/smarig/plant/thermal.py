"""Lumped thermal balance of one wire (thesis eq. 6-1, with latent heat and a temperature-dependent h).

    C dT/dt = P_joule - h(T) A_s (T - T_amb) - L m dxi/dt

C = rho c V (J/K), A_s = pi d L, h(T) = h0 + h_slope (T - T_amb) (free
convection in still air grows with the temperature difference; the slope also
stands in for radiation), L the latent heat of the transformation (absorbed
on heating, released on cooling). P_joule comes from :mod:`smarig.plant.circuit`.
"""

from __future__ import annotations

from smarig.plant.params import WireParams


def convection_coefficient(wire: WireParams, t_c: float) -> float:
    """h(T), W/(m^2 K), never below h0 / 2 (cooler than ambient)."""
    h = wire.h0_w_m2k + wire.h_slope_w_m2k2 * (t_c - wire.ambient_c)
    return max(h, 0.5 * wire.h0_w_m2k)


def heat_loss_w(wire: WireParams, t_c: float) -> float:
    """Convective loss h(T) A_s (T - T_amb), W."""
    return convection_coefficient(wire, t_c) * wire.surface_m2 * (t_c - wire.ambient_c)


def steady_temperature_c(wire: WireParams, power_w: float) -> float:
    """Temperature (°C) where a constant ``power_w`` balances the loss (no transformation)."""
    a = wire.surface_m2
    h0, k = wire.h0_w_m2k, wire.h_slope_w_m2k2
    if k == 0.0:
        return wire.ambient_c + power_w / (h0 * a)
    # k a x^2 + h0 a x - P = 0, x = T - T_amb
    x = (-h0 * a + ((h0 * a) ** 2 + 4.0 * k * a * power_w) ** 0.5) / (2.0 * k * a)
    return wire.ambient_c + x


def latent_heat_j(wire: WireParams) -> float:
    """Heat of a full transformation of the wire, J."""
    return wire.latent_heat_j_kg * wire.mass_kg
