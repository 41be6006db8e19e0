"""Rig fragments: per-wire sections fill the recipe's keys; merging keeps the other wires."""

from __future__ import annotations

import pytest
import yaml
from helpers import prfc_recipe

from _shared import CONFIGS
from smarig.errors import RecipeError
from smarig.recipe import load_recipe
from smarig.recipe.rigfile import (
    diff_lines,
    merge_phase_resistances,
    merge_wire_sections,
    read_fragment,
    write_fragment,
)

PH1 = {"r_mf_ohm": 1.514, "r_as_ohm": 1.533, "r_af_ohm": 1.475, "r_ms_ohm": 1.469, "stroke_mm": 0.87}
PH2 = {"r_mf_ohm": 1.413, "r_as_ohm": 1.447, "r_af_ohm": 1.392, "r_ms_ohm": 1.359, "stroke_mm": 0.72}


def section(ph, heat_s, duty):
    return {"heat_s": heat_s, "phase_resistances": ph, "hold_duty": duty,
            "provenance": {"date": "2026-01-01T00:00:00Z", "runs": {}}}


@pytest.fixture
def fragment(tmp_path):
    p = tmp_path / "rig.yaml"
    write_fragment(p, {"commissioned": {"sma1": section(PH1, 4.5, 21.0),
                                        "sma2": section(PH2, 3.0, 11.0),
                                        "spare": section(PH2, 3.0, 11.0)}}, "test rig")
    return p


def test_prfc_takes_heating_time_phase_resistances_and_hold_duty_from_the_sections(tmp_path,
                                                                                   fragment):
    c = load_recipe(prfc_recipe(tmp_path, fragment)).controller
    assert c.heating.heat_s_per_wire == {"sma1": 4.5, "sma2": 3.0}
    assert c.hold.first_duty_per_wire == {"sma1": 21.0, "sma2": 11.0}
    assert c.phase_resistances["sma2"].r_ms_ohm == pytest.approx(1.359)
    assert "spare" not in c.phase_resistances  # a wire the rig does not name is ignored


def test_the_recipe_and_set_win_over_the_fragment(tmp_path, fragment):
    p = prfc_recipe(tmp_path, fragment)
    doc = yaml.safe_load(p.read_text())
    doc["controller"]["hold"]["first_duty_per_wire"] = {"sma1": 30.0}
    p.write_text(yaml.safe_dump(doc))
    loaded = load_recipe(p, overrides=["controller.heating.heat_s_per_wire.sma2=2.5"])
    c = loaded.controller
    assert c.hold.first_duty_per_wire == {"sma1": 30.0, "sma2": 11.0}
    assert c.heating.heat_s_per_wire == {"sma1": 4.5, "sma2": 2.5}
    assert set(loaded.data["commissioned"]) == {"sma1", "sma2", "spare"}  # kept for run.yaml


def test_prdfc_takes_phase_resistances_and_the_hold_start_duty(tmp_path, fragment):
    doc = yaml.safe_load((CONFIGS / "prdfc_step.yaml").read_text())
    doc["include"] = str(fragment)
    assert "hold_start_duty" not in doc["controller"]  # the shipped recipe takes it from its fragment
    p = tmp_path / "prdfc.yaml"
    p.write_text(yaml.safe_dump(doc))
    c = load_recipe(p).controller
    assert c.hold_start_duty == {"sma1": 21.0, "sma2": 11.0}
    assert c.phase_resistances["sma1"].stroke_mm == pytest.approx(0.87)


def test_prdfc_caps_each_hold_at_a_factor_of_its_commissioned_duty(tmp_path, fragment):
    # hold_cap_factor scales the fragment's hold duty into the hold's per-wire cap: a hold
    # that needs more than its balance duty is warming its wire (its R rises with T), not
    # holding it (docs/prdfc.md)
    from smarig.control.prdfc import PRDFCController
    from smarig.runner.modes import build_controller

    doc = yaml.safe_load((CONFIGS / "prdfc_step.yaml").read_text())
    doc["include"] = str(fragment)
    doc["controller"]["hold"]["max_duty_per_wire"] = {"sma2": 5.0}
    p = tmp_path / "prdfc.yaml"
    p.write_text(yaml.safe_dump(doc))
    plain = load_recipe(p)
    assert plain.controller.hold_cap_factor is None
    assert plain.controller.hold_caps(["sma1", "sma2"]) == (60.0, 5.0)
    capped = load_recipe(p, overrides=["controller.hold_cap_factor=1.05"])
    # sma1: 1.05 x 21 under the recipe's 60; sma2: its own 5 counts stay below 1.05 x 11
    assert capped.controller.hold_caps(["sma1", "sma2"]) == pytest.approx((22.05, 5.0))
    ctl = build_controller(capped)
    assert isinstance(ctl, PRDFCController)
    assert ctl.s.hold_max_duty == pytest.approx((22.05, 5.0))
    with pytest.raises(RecipeError, match="hold_cap_factor"):
        load_recipe(p, overrides=["controller.hold_cap_factor=0.5"])


def test_one_phase_resistance_set_on_the_command_line_keeps_the_fragments_others(tmp_path,
                                                                               fragment):
    c = load_recipe(prfc_recipe(tmp_path, fragment),
                    overrides=["controller.phase_resistances.sma2.r_af_ohm=1.37"]).controller
    assert c.phase_resistances["sma2"].r_af_ohm == 1.37
    assert c.phase_resistances["sma2"].r_ms_ohm == pytest.approx(1.359)  # the fragment's


def test_a_malformed_section_names_its_key(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("commissioned:\n  sma1: 3\n")
    with pytest.raises(RecipeError, match=r"commissioned\.sma1: expected a mapping"):
        load_recipe(prfc_recipe(tmp_path, p))


def test_merging_one_wire_keeps_the_others_and_shows_what_changed(fragment):
    doc = read_fragment(fragment)
    new, diff = merge_wire_sections(doc, {"sma2": section(dict(PH2, r_ms_ohm=1.362), 3.5, 11.0)})
    assert new["commissioned"]["sma1"] == doc["commissioned"]["sma1"]
    assert new["commissioned"]["sma2"]["heat_s"] == 3.5
    assert "~ sma2.heat_s: 3 -> 3.5 (+16.7 %)" in diff
    assert any(line.startswith("~ sma2.phase_resistances.r_ms_ohm: 1.359 -> 1.362") for line in diff)
    assert not [line for line in diff if line.startswith(("~ sma1", "+ sma1", "- sma1"))]
    assert merge_wire_sections(new, {"sma2": new["commissioned"]["sma2"]})[1] == []


def test_identify_merge_updates_either_shape():
    old = {"controller": {"phase_resistances": {"sma1": PH1}}}
    new, diff = merge_phase_resistances(old, {"sma2": PH2})
    assert new["controller"]["phase_resistances"] == {"sma1": PH1, "sma2": PH2}
    assert diff[0].startswith("+ sma2.")
    frag = {"commissioned": {"sma1": section(PH1, 4.5, 21.0)}}
    new, diff = merge_phase_resistances(frag, {"sma1": dict(PH1, stroke_mm=0.9)})
    assert new["commissioned"]["sma1"]["hold_duty"] == 21.0  # the rest of the section kept
    assert diff == ["~ sma1.phase_resistances.stroke_mm: 0.87 -> 0.9 (+3.4 %)"]


def test_diff_of_a_new_wire_lists_its_values():
    d = diff_lines({}, {"sma1": {"heat_s": 5.0}})
    assert d == ["+ sma1.heat_s: 5"]


def test_the_shipped_simulated_fragment_loads_into_prfc_and_prdfc_and_says_it_is_simulated(
        tmp_path):
    frag = CONFIGS / "rigs" / "sim-sma.yaml"
    assert "produced by `smarig commission`" in frag.read_text().splitlines()[0]
    assert "SIMULATED" in frag.read_text()
    c = load_recipe(prfc_recipe(tmp_path, frag)).controller
    assert set(c.phase_resistances) == set(c.heating.heat_s_per_wire) == {"sma1", "sma2"}
    assert set(c.hold.first_duty_per_wire) == {"sma1", "sma2"}
    doc = yaml.safe_load((CONFIGS / "prdfc_ramp.yaml").read_text())
    doc["include"] = str(frag)
    doc["controller"].pop("hold_start_duty", None)
    p = tmp_path / "prdfc.yaml"
    p.write_text(yaml.safe_dump(doc))
    assert set(load_recipe(p).controller.hold_start_duty) == {"sma1", "sma2"}


@pytest.mark.parametrize("name", ["prfc.yaml", "prdfc_step.yaml", "prdfc_ramp.yaml",
                                  "prdfc_square.yaml"])
def test_the_shipped_recipes_take_their_wire_constants_from_the_simulated_fragment(name):
    text = (CONFIGS / name).read_text()
    for key in ("heat_s_per_wire:", "first_duty_per_wire:", "hold_start_duty:", "r_ms_ohm"):
        assert key not in [w for line in text.splitlines()
                           if not line.lstrip().startswith("#") for w in line.split()], (name, key)
    frag = yaml.safe_load((CONFIGS / "rigs" / "sim-sma.yaml").read_text())["commissioned"]
    loaded = load_recipe(CONFIGS / name)
    c = loaded.controller
    for w, sec in frag.items():
        assert c.phase_resistances[w].r_ms_ohm == sec["phase_resistances"]["r_ms_ohm"]
        if loaded.mode == "prfc":
            assert c.heating.heat_s_per_wire[w] == sec["heat_s"]
            assert c.hold.first_duty_per_wire[w] == sec["hold_duty"]
        else:
            assert c.hold_start_duty[w] == sec["hold_duty"]


def test_a_prfc_recipe_without_a_fragment_says_what_is_missing(tmp_path):
    doc = yaml.safe_load((CONFIGS / "prfc.yaml").read_text())
    del doc["include"]
    p = tmp_path / "bare.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(RecipeError, match=r"controller\.phase_resistances: required key is missing"):
        load_recipe(p)


def test_commission_fit_runs_smarig_fit_on_each_wires_moving_pulses(tmp_path, monkeypatch):
    # the wiring of --fit only (the fit itself: tests/fit); smarig fit takes minutes
    from types import SimpleNamespace

    import smarig.cli.cmd_fit as cmd_fit
    from smarig.cli.cmd_commission import fit_presets
    from smarig.commission.ladder import PulseResult

    calls = []
    monkeypatch.setattr(cmd_fit, "run_fit", lambda args: calls.append(args) or 0)
    # "c": the last pulse, which ran on into the hold scan (not a binary pulse to fit)
    o = SimpleNamespace(wire="sma2", pulses=[(PulseResult(1.0, 0.001, False), tmp_path / "a"),
                                             (PulseResult(3.0, 0.7, True), tmp_path / "b"),
                                             (PulseResult(3.5, 0.7, False), tmp_path / "c")],
                        hold_run=tmp_path / "c")
    out = tmp_path / "rig.yaml"
    got = fit_presets(SimpleNamespace(wires=[o]), out, {"sma2": "sma2"})
    assert got == {"sma2": tmp_path / "rig-sma2.fit.yaml"}
    (args,) = calls
    assert args.runs == [str(tmp_path / "b")] and args.wire == "sma2"
    assert args.out == str(tmp_path / "rig-sma2.fit.yaml")
    assert args.base == "sma2"  # the wire's own simulated preset, not the rig's first


def test_a_merge_keeps_the_comment_block_a_lab_wrote_at_the_top(tmp_path):
    from smarig.recipe.rigfile import leading_comments

    p = tmp_path / "phase.yaml"
    p.write_text("# our rig, bench 3\n# shunts measured 2026-12-01\ncontroller:\n"
                 "  phase_resistances: {}\n")
    assert leading_comments(p) == "our rig, bench 3\nshunts measured 2026-12-01\n"
    new, _ = merge_phase_resistances(read_fragment(p), {"sma1": PH1})
    write_fragment(p, new, leading_comments(p))
    assert p.read_text().startswith("# our rig, bench 3\n# shunts measured 2026-12-01\n")
    assert read_fragment(p)["controller"]["phase_resistances"]["sma1"] == PH1
