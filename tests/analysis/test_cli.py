"""The full stack: ``smarig run binary --port sim://`` then analyze / identify / compare / report / plot.

``analyze`` on a sim:// run is held to the same thesis criteria applied to the
plant directly (:func:`smarig.plant.experiments.binary_cycle` sampled like the
firmware, then :func:`smarig.analysis.cycle.cycle_figures`), which is how the
calibration table of docs/simulator.md is produced. Tolerances: T_ab and
T_bc 0.15 s, maximum displacement 0.02 mm, T_cd, T_df and cycle time 15 %
(different noise draws, and sim:// folds the measurement pulse in per
sample window rather than as a mean duty).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from test_plant_runs import major_heat_s

from _shared import ROOT
from smarig.analysis.cycle import cycle_figures
from smarig.cli import EXIT_ANALYSIS, main
from smarig.plant import Rig
from smarig.plant.experiments import binary_cycle

BINARY = ROOT / "configs" / "binary.yaml"
DURATION_S = 150.0
CONTRACT = (
    "wire",
    "heat_on_s",
    "heat_off_s",
    "release_s",
    "T_ab_s",
    "T_bc_s",
    "T_cd_s",
    "T_df_s",
    "cycle_s",
    "max_disp_mm",
    "ms_disp_mm",
    "ms_s",
    "mf_s",
    "offset_mm",
)


def run_cli(capsys, *argv: str) -> tuple[int, str]:
    capsys.readouterr()
    rc = main(list(argv))
    return rc, capsys.readouterr().out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A major-loop binary run of sma1 on sim:// and one 4 s longer (overheated)."""
    base = tmp_path_factory.mktemp("cli")
    hs = major_heat_s("sma1") + 0.5  # sim:// completes the stroke ~0.2 s later than binary_cycle
    out = {}
    for name, heat in (("major", hs), ("long", hs + 4.0)):
        d = base / name
        rc = main(
            [
                "run",
                "binary",
                "--port",
                "sim://",
                "--recipe",
                str(BINARY),
                "--out",
                str(d),
                "--quiet",
                "--duration",
                str(DURATION_S),
                "--set",
                f"controller.heat_s={heat}",
                "--set",  # the long run overheats on purpose: explicit heat-budget override
                "rig.heat_budget.max_temp_c=200",
            ]
        )
        assert rc == 0
        out[name] = (d, heat)
    return out


def test_analyze_json_contract(runs, capsys):
    d, heat = runs["major"]
    rc, text = run_cli(capsys, "analyze", str(d), "--json")
    assert rc == 0
    doc = json.loads(text)
    assert doc["run"] == str(d) and doc["mode"] == "binary" and doc["tracking"] == {}
    (c,) = doc["cycles"]
    assert set(CONTRACT) <= set(c) and "energy_j" in c
    assert c["wire"] == "sma1"
    assert c["heat_off_s"] - c["heat_on_s"] == pytest.approx(heat, abs=0.06)
    assert c["T_ab_s"] + c["T_bc_s"] == pytest.approx(c["heat_off_s"] - c["heat_on_s"], abs=1e-3)
    assert c["cycle_s"] == pytest.approx(
        c["T_ab_s"] + c["T_bc_s"] + c["T_cd_s"] + c["T_df_s"], abs=1e-3
    )
    assert c["ms_disp_mm"] == pytest.approx(0.9 * c["max_disp_mm"], abs=1e-3)


def test_analyze_agrees_with_the_plant_directly(runs, capsys):
    d, heat = runs["major"]
    c = json.loads(run_cli(capsys, "analyze", str(d), "--json")[1])["cycles"][0]
    rig = Rig.from_presets(["sma1"], ambient_c=24.0, seed=11, noise=True)
    tr = binary_cycle(rig, 0, heat, pre_s=5.0, post_s=DURATION_S - 5.0 - heat)
    ref = cycle_figures(tr.t_s, tr.disp_mm, 5.0, 5.0 + heat).as_dict()
    for key, tol in (("T_ab_s", 0.15), ("T_bc_s", 0.15), ("max_disp_mm", 0.02)):
        assert c[key] == pytest.approx(ref[key], abs=tol), key
    for key in ("T_cd_s", "T_df_s", "cycle_s"):
        assert c[key] == pytest.approx(ref[key], rel=0.15), key


def test_energy_matches_the_circuit(runs, capsys):
    """Energy of the pulse: duty 1 for the heating time at I = V / (R + R_shunt + R_ds(on)), P = I^2 R."""
    from smarig.plant import RIG_PRESETS
    from smarig.record import read_run

    d, heat = runs["major"]
    c = json.loads(run_cli(capsys, "analyze", str(d), "--json")[1])["cycles"][0]
    run = read_run(d)
    p = RIG_PRESETS["sma1"]
    on = (run.t >= c["heat_on_s"]) & (run.t < c["heat_off_s"])
    r = run.wire("sma1", "r_ohm")[on]
    power = (p.supply_v / (r + p.r_shunt_ohm + p.r_ds_on_ohm)) ** 2 * r
    expected = float(np.sum(power) * 0.05)
    assert c["energy_j"] == pytest.approx(expected, rel=0.03)


def test_identify_json_and_fragment(runs, capsys, tmp_path):
    d, _ = runs["major"]
    frag = tmp_path / "phase.yaml"
    rc, text = run_cli(capsys, "identify", str(d), "--json", "--write", str(frag))
    assert rc == 0
    (w,) = json.loads(text)["wires"]
    assert set(w) == {"wire", "R_mf_ohm", "R_as_ohm", "R_af_ohm", "R_ms_ohm", "stroke_mm"}
    data = yaml.safe_load(frag.read_text())
    got = data["controller"]["phase_resistances"]["sma1"]
    assert set(got) == {"r_mf_ohm", "r_as_ohm", "r_af_ohm", "r_ms_ohm", "stroke_mm"}
    for k in ("mf", "as", "af", "ms"):
        assert got[f"r_{k}_ohm"] == pytest.approx(w[f"R_{k}_ohm"], abs=1e-5)
    assert 1.3 < w["R_af_ohm"] < w["R_mf_ohm"] < w["R_as_ohm"] < 1.7


def test_identify_refuses_overheated_with_exit_4(runs, capsys):
    d, _ = runs["long"]
    capsys.readouterr()
    assert main(["identify", str(d)]) == EXIT_ANALYSIS
    assert "overheated" in capsys.readouterr().err


def test_compare_improvement_is_eq_4_8(runs, capsys, tmp_path):
    long_d, _ = runs["long"]
    major_d, _ = runs["major"]
    png = tmp_path / "cmp.png"
    rc, text = run_cli(capsys, "compare", str(long_d), str(major_d), "--json", "--out", str(png))
    assert rc == 0 and png.stat().st_size > 1000
    doc = json.loads(text)
    a = json.loads(run_cli(capsys, "analyze", str(long_d), "--json")[1])["cycles"][0]["cycle_s"]
    b = json.loads(run_cli(capsys, "analyze", str(major_d), "--json")[1])["cycles"][0]["cycle_s"]
    (imp,) = doc["improvements"]
    assert imp["improvement_pct"] == pytest.approx((a - b) / a * 100.0, abs=0.02)
    assert imp["per_wire_pct"]["sma1"] == pytest.approx(imp["improvement_pct"], abs=0.02)
    assert doc["runs"][0]["heat_start_s"] == pytest.approx(5.0, abs=0.06)


def test_report_is_self_contained(runs, capsys, tmp_path):
    d, _ = runs["major"]
    out = tmp_path / "r.html"
    rc, _ = run_cli(capsys, "report", str(d), "--out", str(out))
    assert rc == 0
    html = out.read_text()
    assert html.count("src='data:image/png;base64,") >= 3
    assert "http://" not in html and "https://" not in html
    assert "<th>T_cd<br>" in html and "<th>R_ms<br>" in html  # headings: name, then unit


def test_analyze_exit_4_without_heating(tmp_path, capsys):
    d = tmp_path / "idle"
    assert (
        main(
            [
                "run",
                "binary",
                "--port",
                "sim://",
                "--recipe",
                str(BINARY),
                "--out",
                str(d),
                "--quiet",
                "--duration",
                "3",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main(["analyze", str(d)]) == EXIT_ANALYSIS
    assert "nothing to analyse" in capsys.readouterr().err
