"""``smarig commission`` end to end on sim:// (the simulated sma1 and sma2), then PRFC with
the fragment and no other constant. One commissioning shared (conftest), one PRFC run.

The tests assert the procedure's rules and PRFC's floors, not the values measured today
(the simulated wires are recalibrated from time to time)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from helpers import assert_floors, device_s, prfc_figures, prfc_recipe, run_commission

from smarig.cli import EXIT_FAILED, main
from smarig.record import read_run

pytestmark = pytest.mark.slow

BUDGET_S = 10.0  # configs/prfc.yaml controller.heating.max_heat_s (the ladder's budget today)


def _pulses(work, wire):
    return sorted((work / wire).glob("pulse-*s"))


def _heated_s(run_dir, wire):
    run = read_run(run_dir)
    on = [float(e["t_s"]) for e in run.events if e["wire"] == wire and e["kind"] == "heat_on"]
    off = [float(e["t_s"]) for e in run.events if e["wire"] == wire and e["kind"] == "heat_off"]
    return off[0] - on[0]


@pytest.fixture(scope="module")
def prfc(sim_commissioned, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("prfc_commissioned")
    frag = sim_commissioned["fragment"]
    return prfc_figures(prfc_recipe(tmp, frag), frag, tmp / "prfc")


def test_commissioning_succeeds_and_writes_one_section_per_wire(sim_commissioned):
    assert sim_commissioned["rc"] == 0, sim_commissioned["err"]
    doc = yaml.safe_load(sim_commissioned["fragment"].read_text())
    assert set(doc["commissioned"]) == {"sma1", "sma2"}
    for w, sec in doc["commissioned"].items():
        assert set(sec) == {"heat_s", "phase_resistances", "hold_duty", "provenance"}
        ph = sec["phase_resistances"]
        assert ph["r_as_ohm"] > ph["r_mf_ohm"] > ph["r_af_ohm"], (w, ph)
        assert ph["stroke_mm"] > 0.3
        assert 0 < sec["hold_duty"] < 60
        prov = sec["provenance"]
        assert prov["firmware"].startswith("smarig")
        assert prov["smarig_version"] and prov["date"]
        assert read_run(prov["runs"]["chosen"]).summary["status"] == "success"
        # the scan's duty was checked in a 60 s PRFC hold, raised by 5 % rungs per try that
        # drifted (one to three rungs, as far as its creep said it fell short)
        checks = prov["hold_checks"]
        assert checks and checks[-1].split(": ")[1].startswith("held"), checks
        assert all(c.split(": ")[1].startswith("drifted") for c in checks[:-1]), checks
        rungs = [int(c.split("next try ")[1].split()[0]) if "next try" in c else 1
                 for c in checks[:-1]]
        assert all(1 <= r <= 3 for r in rungs), checks
        assert sec["hold_duty"] == pytest.approx(
            prov["scan_duty"] * 1.05 ** sum(rungs), abs=0.02 * len(checks))
    assert sim_commissioned["fragment"].read_text().startswith("# Rig fragment produced by")
    assert sim_commissioned["fragment"].with_suffix(".report.html").stat().st_size > 10_000


def test_the_heating_time_is_the_shortest_pulse_within_2_percent_of_the_largest_stroke(
        sim_commissioned):
    doc = yaml.safe_load(sim_commissioned["fragment"].read_text())
    for sec in doc["commissioned"].values():
        strokes = {float(k): v for k, v in sec["provenance"]["strokes_mm"].items()}
        full = max(strokes.values())
        assert strokes[sec["heat_s"]] >= 0.98 * full
        shorter = [h for h, s in strokes.items() if h < sec["heat_s"] and s >= 0.98 * full]
        # a shorter pulse within 2 % was refused by identify (too short a pulse)
        for h in shorter:
            assert h == pytest.approx(sec["heat_s"] - 0.5)
        assert sec["heat_s"] - 0.5 in strokes  # resolved to 0.5 s


def test_no_pulse_reaches_the_budget_and_the_others_stay_cold(sim_commissioned):
    work = sim_commissioned["work"]
    doc = yaml.safe_load(sim_commissioned["fragment"].read_text())
    for w, other in (("sma1", "sma2"), ("sma2", "sma1")):
        hold = doc["commissioned"][w]["provenance"]["runs"]["hold"]
        for d in [*_pulses(work, w), Path(hold)]:
            assert _heated_s(d, w) < BUDGET_S
            run = read_run(d)
            assert not run.col(f"{other}_duty").any(), d


def test_two_wires_take_at_most_15_minutes_of_device_time(sim_commissioned):
    total = device_s(sim_commissioned["out"])
    print(f"commissioning sma1 + sma2 on sim://: {total:.0f} s of device time")
    assert total <= 15 * 60


def test_prfc_with_the_fragment_meets_the_floors(prfc):
    assert_floors(prfc, cycles=5)


def test_a_second_run_continues_from_the_records_and_changes_nothing(sim_commissioned):
    before = yaml.safe_load(sim_commissioned["fragment"].read_text())
    again = run_commission(sim_commissioned["tmp"])
    assert again["rc"] == 0, again["err"]
    line = next(ln for ln in again["out"].splitlines() if ln.startswith("rig device time"))
    new_s = float(line.split("; ")[1].split(" s run now")[0])
    assert new_s <= 3.5, line  # only the checks before heat are repeated (no heat)
    assert "pulse 1 of" in again["out"] and "s) at 5 V" not in again["out"]  # no pulse re-run
    after = yaml.safe_load(sim_commissioned["fragment"].read_text())
    for w in ("sma1", "sma2"):
        a, b = dict(after["commissioned"][w]), dict(before["commissioned"][w])
        a.pop("provenance"), b.pop("provenance")
        assert a == b


def test_identify_write_merges_into_the_fragment(sim_commissioned, tmp_path, capsys):
    doc = yaml.safe_load(sim_commissioned["fragment"].read_text())
    frag = tmp_path / "rig.yaml"
    frag.write_text(sim_commissioned["fragment"].read_text())
    # identify on sma2's chosen pulse again: only sma2's entry is touched (unchanged)
    chosen = doc["commissioned"]["sma2"]["provenance"]["runs"]["chosen"]
    capsys.readouterr()
    assert main(["identify", chosen, "--wire", "sma2", "--write", str(frag)]) == 0
    text = capsys.readouterr().out
    assert "kept sma1" in text and "(no change)" in text
    new = yaml.safe_load(frag.read_text())
    assert new["commissioned"]["sma1"] == doc["commissioned"]["sma1"]
    assert new["commissioned"]["sma2"]["hold_duty"] == doc["commissioned"]["sma2"]["hold_duty"]
    # a plain fragment: the second wire's identify keeps the first's entry
    plain = tmp_path / "phase.yaml"
    sma1 = doc["commissioned"]["sma1"]["provenance"]["runs"]["chosen"]
    assert main(["identify", sma1, "--wire", "sma1", "--write", str(plain)]) == 0
    capsys.readouterr()
    assert main(["identify", chosen, "--wire", "sma2", "--write", str(plain), "--json"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["wires"][0]["wire"] == "sma2"  # --json: stdout stays JSON
    assert "kept sma1" in cap.err
    table = yaml.safe_load(plain.read_text())["controller"]["phase_resistances"]
    assert set(table) == {"sma1", "sma2"}


def test_a_wire_whose_loop_needs_more_than_its_budget_stops_and_says_so(tmp_path):
    # sma1 needs about 5 s at 5 V; a 2.5 s budget (the PRFC safety cut set lower) cannot
    # give its full stroke
    res = run_commission(tmp_path, "sim://", "--wires", "sma1",
                         "--set", "controller.heating.max_heat_s=2.5",
                         "--set", "controller.heating.heat_s_per_wire={}")
    assert res["rc"] == EXIT_FAILED
    assert "needs longer heating than its budget" in res["err"]
    assert "2.5 s" in res["err"]
    pulses = _pulses(res["work"], "sma1")
    assert pulses
    assert all(_heated_s(d, "sma1") < 2.5 for d in pulses)
    assert not res["fragment"].exists()


def test_a_failed_check_stops_before_any_heat_with_one_line(tmp_path):
    # a shunt entered 10x too large: the computed resistance is far outside the range
    res = run_commission(tmp_path, "sim://", "--wires", "sma2",
                         "--set", "rig.wires[1].r_shunt_ohm=11")
    assert res["rc"] == EXIT_FAILED
    line = res["err"].strip().splitlines()[-1]
    assert "sma2: check before heating failed: resistance" in line
    assert "outside interlocks.r_min_ohm" in line and "r_shunt_ohm" in line
    assert not (res["work"] / "sma2").exists()  # no pulse was run
