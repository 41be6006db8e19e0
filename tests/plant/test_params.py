"""Presets, overrides and preset files."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace

import pytest
import yaml

from smarig.errors import PlantError
from smarig.plant import (
    PRESETS,
    RIG_PRESETS,
    RigParams,
    WireParams,
    load_preset_file,
    preset,
    rig_preset,
)
from smarig.plant.params import wire_to_dict


def test_presets_carry_the_thesis_conditions():
    assert set(PRESETS) == {"sma1", "sma2", "ch6", "lumped", "sma1_nodes", "sma2_nodes"}
    assert PRESETS["sma1"].ambient_c == 24.0 and PRESETS["sma2"].ambient_c == 24.0
    assert PRESETS["ch6"].ambient_c == 22.0
    assert RIG_PRESETS["sma1"].pretension_n == 3.27
    assert RIG_PRESETS["ch6"].pretension_n == 2.75
    for rig in RIG_PRESETS.values():
        assert rig.spring_n_per_m == 653.3
        assert rig.r_shunt_ohm == 1.1
    ch6 = PRESETS["ch6"]
    assert (ch6.as_c, ch6.af_c, ch6.ms_c, ch6.mf_c) == (50.2, 80.1, 28.0, 22.0)
    assert (ch6.h0_w_m2k, ch6.latent_heat_j_kg) == (165.0, 0.0)
    assert ch6.q_c + ch6.e_c == pytest.approx(27.78, abs=0.01)


def test_eq_6_14_meets_ms_for_full_transformation():
    for name in ("sma1", "sma2"):
        w = PRESETS[name]
        assert w.q_c + w.e_c == pytest.approx(w.ms_c, abs=1e-9)


def test_geometry():
    w = PRESETS["sma1"]
    assert w.diameter_m == 0.5e-3 and w.length_m == 0.140
    assert w.heat_capacity_j_k == pytest.approx(0.1495, rel=2e-3)


def test_overrides_and_errors():
    w = preset("sma1", ambient_c=22)
    assert w.ambient_c == 22 and w.as_c == PRESETS["sma1"].as_c
    assert dataclasses.replace(w, ambient_c=30).ambient_c == 30
    with pytest.raises(PlantError, match="expected one of"):
        preset("sma9")
    with pytest.raises(PlantError, match="use rig_preset"):
        preset("sma1", pretension_n=1.0)
    with pytest.raises(PlantError, match="unknown"):
        preset("sma1", colour=1)
    assert rig_preset("ch6", pretension_n=3.0).pretension_n == 3.0
    with pytest.raises(PlantError, match="as_c < af_c"):
        preset("sma1", af_c=10.0)
    with pytest.raises(PlantError, match="positive"):
        WireParams(diameter_m=-1.0)
    with pytest.raises(PlantError, match="r_shunt_ohm"):
        RigParams(r_shunt_ohm=0.0)


def test_yaml_preset_file_round_trip(tmp_path):
    w = preset("ch6", ambient_c=25.0)
    path = tmp_path / "fit.yaml"
    path.write_text(yaml.safe_dump(wire_to_dict(w)))
    assert load_preset_file(path) == w
    path.write_text("base: sma2\nas_c: 61.5\n")
    loaded = load_preset_file(path)
    assert loaded.as_c == 61.5 and loaded.af_c == PRESETS["sma2"].af_c
    # YAML 1.1 reads 5e-6 (no dot) as the text '5e-6': still the number
    path.write_text("base: sma2\nalpha_a_per_k: 5e-6\nh0_w_m2k: '+4E1'\n")
    loaded = load_preset_file(path)
    assert loaded.alpha_a_per_k == 5e-6 and loaded.h0_w_m2k == 40.0


@pytest.mark.parametrize(
    "text, message",
    [
        ("- 1\n- 2\n", "mapping"),
        ("base: nope\n", "base"),
        ("colour: red\n", "unknown"),
        ("as_c: warm\n", "as_c: expected a number"),
        ("as_c: 1e\n", "as_c: expected a number"),
        ("as_c: nan\n", "as_c: expected a number"),
        ("af_c: 1.0\n", "as_c < af_c"),
        ("a: [\n", "YAML"),
    ],
)
def test_yaml_preset_file_errors_name_the_file(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(PlantError, match=message) as info:
        load_preset_file(path)
    assert "bad.yaml" in str(info.value)


def test_file_preset_name(tmp_path):
    path = tmp_path / "fitted.yaml"
    path.write_text("base: sma1\nms_c: 56.0\nq_c: -18.5\n")
    w = preset(f"file:{path}", ambient_c=21.0)
    assert (w.ms_c, w.q_c, w.ambient_c) == (56.0, -18.5, 21.0)
    assert w.as_c == PRESETS["sma1"].as_c
    with pytest.raises(PlantError, match="file:PATH"):
        preset("fitted.yaml")


@pytest.mark.parametrize("field", ["ambient_c", "stroke_m", "alpha_a_per_k", "r_a_slope_ohm_k"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_constant_is_refused_by_name(field, bad):
    """A nan or an inf would run silently into every output of the plant."""
    with pytest.raises(PlantError, match=f"{field}: expected finite numbers"):
        replace(PRESETS["sma1_nodes"], **{field: bad})
    with pytest.raises(PlantError, match="ms_poly: expected finite numbers"):
        replace(PRESETS["ch6"], ms_poly=(5.24, math.nan, 11.5, -4.94, 1.0))


@pytest.mark.parametrize(
    "base, field, value, where",
    [
        ("sma1_nodes", "end_heat_capacity_j_k", 1e-12, "end node"),
        ("sma1_nodes", "conductivity_w_mk", 1e9, "wire node"),
        ("sma1", "h0_w_m2k", 1e9, "wire node 0"),
        ("sma1", "density_kg_m3", 1e-12, "wire node 0"),
    ],
)
def test_a_wire_the_explicit_step_cannot_integrate_is_refused_when_the_rig_is_built(
    base, field, value, where
):
    from smarig.plant import Rig

    w = replace(PRESETS[base], **{field: value})
    with pytest.raises(PlantError, match=f"integration step of 50 ms .*\\({where}") as info:
        Rig([w, PRESETS["sma2"]], RIG_PRESETS["sma1"])
    assert "max_substep_s" in str(info.value)
    # a step under the wire's time constant integrates it: the check is the step's, not the wire's
    if field == "end_heat_capacity_j_k":
        ok = replace(PRESETS[base], end_heat_capacity_j_k=5e-4)
        Rig([ok, PRESETS["sma2"]], replace(RIG_PRESETS["sma1"], max_substep_s=0.001))
        with pytest.raises(PlantError):
            Rig([ok, PRESETS["sma2"]], RIG_PRESETS["sma1"])


def test_every_shipped_wire_is_well_inside_the_step():
    from smarig.plant import Rig

    for name, w in PRESETS.items():
        Rig([w], RIG_PRESETS.get(name, RIG_PRESETS["sma1"]))  # no PlantError
        # and still with the step ten times longer: a margin, not a coincidence
        Rig([w], replace(RIG_PRESETS.get(name, RIG_PRESETS["sma1"]), max_substep_s=0.5))
