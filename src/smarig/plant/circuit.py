"""Heating and sensing circuit of one wire (the thesis's rig).

    5 V --- v1 --[ wire R ]-- v2 --[ shunt 1.1 ohm ]-- v3 --[ MOSFET R_ds(on) ]-- ground

With the MOSFET on, I = V / (R + R_shunt + R_ds + R_series); v1 = V - I R_series,
v2 = v1 - I R, v3 = I R_ds. With it off no current flows and every tap sits at
the supply. eq. 3-1, R = R_shunt (v1 - v2) / (v2 - v3), then returns R.
"""

from __future__ import annotations

from smarig.plant.params import RigParams


def on_current_a(rig: RigParams, r_wire_ohm: float) -> float:
    """Current with the MOSFET fully on, A."""
    return rig.supply_v / (r_wire_ohm + rig.r_shunt_ohm + rig.r_ds_on_ohm + rig.r_series_ohm)


def joule_power_w(rig: RigParams, r_wire_ohm: float, duty: float, r_lead_ohm: float = 0.0) -> float:
    """Mean Joule power reaching the wire for a MOSFET on-fraction ``duty`` in [0, 1], W.

    ``r_wire_ohm`` is the tap-to-tap resistance, ``r_lead_ohm`` the part of it that
    does not heat the wire.
    """
    i = on_current_a(rig, r_wire_ohm)
    return duty * i * i * (r_wire_ohm - r_lead_ohm)


def tap_volts(rig: RigParams, r_wire_ohm: float, mosfet_on: bool) -> tuple[float, float, float]:
    """Noise-free (v1, v2, v3), V."""
    if not mosfet_on:
        v = rig.supply_v
        return v, v, v
    i = on_current_a(rig, r_wire_ohm)
    v1 = rig.supply_v - i * rig.r_series_ohm
    v3 = i * rig.r_ds_on_ohm
    return v1, v3 + i * rig.r_shunt_ohm, v3


def resistance_from_taps(r_shunt_ohm: float, v1: float, v2: float, v3: float) -> float:
    """Eq. 3-1, ohm (nan when no current flows)."""
    den = v2 - v3
    if den == 0.0:
        return float("nan")
    return r_shunt_ohm * (v1 - v2) / den
