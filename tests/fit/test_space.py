"""Free-parameter names, bounds, the default set, validity nudges and the optimiser coordinates."""

from __future__ import annotations

import numpy as np
import pytest

from smarig.fit import FitError, default_free
from smarig.fit.space import Coordinates, apply, expand, get_value, parse_name, spec_for
from smarig.plant import preset


def test_names_and_indices():
    assert parse_name("increase_j[2]") == ("increase_j", 2)
    assert parse_name("h0_w_m2k") == ("h0_w_m2k", None)
    for bad in ("nonsense", "as_c[1]", "increase_j", "ambient_c", "diameter_m"):
        with pytest.raises(FitError):
            parse_name(bad)
    ch6 = preset("ch6")
    assert expand(["increase_j[*]"], ch6) == ["increase_j[1]", "increase_j[2]", "increase_j[3]"]
    with pytest.raises(FitError, match="index out of range"):
        expand(["increase_j[9]"], ch6)
    with pytest.raises(FitError, match="no minor-loop polynomial range"):
        expand(["ms_s_c"], preset("sma1"))


def test_default_free_follows_the_base():
    sma1 = default_free(preset("sma1"))
    for n in (
        "h0_w_m2k",
        "latent_heat_j_kg",
        "as_c",
        "af_c",
        "ms_c",
        "mf_c",
        "q_c",
        "stroke_m",
        "r_m_ohm",
        "r_a_ohm",
        "r_m_slope_ohm_k",
    ):
        assert n in sma1
    assert "specific_heat_j_kgk" not in sma1  # the hidden-temperature scale stays fixed
    ch6 = default_free(preset("ch6"))
    assert "latent_heat_j_kg" not in ch6 and "r_m_slope_ohm_k" not in ch6  # off in the base
    assert {"ms_s_c", "ms_f_c", "increase_j[1]"} <= set(ch6)
    # a node wire adds the spread of its transformation temperatures; a lumped one has none
    assert "ttr_spread_k" in default_free(preset("sma1_nodes"))
    assert "ttr_spread_k" not in sma1


def test_the_node_wires_constants_can_be_freed_by_name():
    """Every constant of the node wire's structure has bounds around the shipped value."""
    base = preset("sma1_nodes")
    for n in ("end_heat_capacity_j_k", "end_contact_w_k", "end_frame_w_k", "conductivity_w_mk",
              "ttr_spread_k", "lead_heat_fraction", "lead_tcr_per_k", "alpha_a_per_k",
              "r_lead_ohm"):
        spec = spec_for(n, base)
        x = get_value(base, n)
        assert spec.lower <= x <= spec.upper and spec.lower < spec.upper and spec.scale > 0, n
    for n in ("n_nodes", "node_grading"):  # the mesh is structure, not a fitted constant
        with pytest.raises(FitError, match="structural"):
            parse_name(n)


def test_apply_keeps_the_wire_valid_and_ties_e_to_ms_and_q():
    base = preset("sma1")
    w = apply(base, ["as_c", "af_c", "ms_c", "mf_c"], [70.0, 60.0, 75.0, 80.0])
    assert w.af_c == pytest.approx(70.5) and w.ms_c == pytest.approx(70.0)
    assert w.mf_c == pytest.approx(69.5)
    w = apply(base, ["ms_c", "q_c"], [base.ms_c + 3.0, base.q_c - 2.0])
    assert w.q_c + w.e_c - w.ms_c == pytest.approx(base.q_c + base.e_c - base.ms_c)


def test_coordinates_round_trip_and_scale_invariance():
    base = preset("sma1")
    names = ["h0_w_m2k", "as_c", "q_c", "r_m_slope_ohm_k", "h_slope_w_m2k2", "stroke_m"]
    specs = tuple(spec_for(n, base) for n in names)
    c = Coordinates(tuple(names), base.ambient_c, base.h0_w_m2k, specs)
    x = np.array([get_value(base, n) for n in names]) * np.array([1.2, 1.05, 0.9, 1.1, 0.8, 1.0])
    assert np.allclose(c.to_physical(c.to_internal(x)), x, rtol=1e-12)
    # doubling h0 along the valley halves the as_c rise above ambient and doubles the slope
    u = c.to_internal(x)
    u2 = u.copy()
    u2[0] += np.log(2.0)
    x2 = c.to_physical(u2)
    assert x2[0] == pytest.approx(2 * x[0])
    assert x2[1] - base.ambient_c == pytest.approx((x[1] - base.ambient_c) / 2)
    assert x2[3] == pytest.approx(2 * x[3]) and x2[4] == pytest.approx(4 * x[4])
    assert x2[5] == pytest.approx(x[5])
