"""Model-based tracking (smarig run tracking): the inverse-model search, the feasibility
check, runs on sim:// against the displacement PI, and a fitted model (slow)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from smarig.analysis.runs import analyze_run
from smarig.control import references as R
from smarig.control.tracking import TrackingSettings, WireModel, feasibility, model_stroke_mm
from smarig.plant import rig_preset
from smarig.plant.inverse import predict
from smarig.plant.params import SMA1
from smarig.recipe import load_recipe
from smarig.record import read_run
from smarig.runner.loop import Runner

ROOT = Path(__file__).resolve().parents[2]
RECIPE = ROOT / "configs" / "tracking.yaml"
PORT = "sim://?wires=sma1,sma2&seed=0"
# one sine period after the lead-in (the shipped recipe has two)
SHORT = ["controller.reference.cycles=1", "duration_s=210"]


def _run(recipe: Path, out: Path, overrides=(), mode=None, port=PORT):
    loaded = load_recipe(recipe, mode=mode, overrides=list(overrides))
    res = Runner(loaded, port, out, command_line=["test"]).run()
    assert res.status == "success", res.reason
    return read_run(out)


def _pi_recipe(tmp: Path) -> Path:
    """configs/tracking.yaml as a displacement PI recipe: same rig and reference, the PI's
    shipped gains, the same wire only."""
    import yaml

    doc = yaml.safe_load(RECIPE.read_text())
    c = doc["controller"]
    doc["mode"] = "displacement"
    doc["controller"] = {"reference": c["reference"], "wires": [c["wire"]], "cool_s": c["cool_s"]}
    p = tmp / "pi.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_duty_for_inverts_the_model_on_its_branch():
    m = WireModel(SMA1, rig_preset("sma1"), 0.0)
    for _ in range(60):  # 3 s at full power: into the transformation
        m.advance(0.05, 1.0)
    assert 0.05 < m.xi < 0.95
    now = m.disp_m()
    for d in (0.2, 0.35):
        target = predict(m.p, m.s, m.e, m.out, 1.0, d, m.mech, m.s2, m.e2, m.out2)
        got = m.duty_for(1.0, target, 0.0, 1.0, 12)
        again = predict(m.p, m.s, m.e, m.out, 1.0, got, m.mech, m.s2, m.e2, m.out2)
        assert again == pytest.approx(target, abs=2e-7)  # 0.2 µm
    assert m.duty_for(1.0, now + 1e-3, 0.0, 1.0, 12) == 1.0  # 1 mm more in 1 s: full heat
    assert m.duty_for(1.0, now - 1e-3, 0.0, 1.0, 12) == 0.0  # 1 mm less: heater off
    assert m.disp_m() == now  # the search worked on a copy


def _settings(ref):
    return TrackingSettings(reference=ref, model=SMA1, circuit=rig_preset("sma1"),
                            pulse_s=1.1e-3, settle_s=30.0)


def test_feasibility_names_falls_faster_than_cooling_and_strokes_beyond_range():
    st = _settings(R.staircase(0, 1, 25.0, start_s=5.0, levels=[0.5, 0.1, 1.2]))
    stroke = model_stroke_mm(st)
    assert 0.6 < stroke < 1.0
    found = feasibility(st, 0.02)
    kinds = [(x.kind, x.start_s) for x in found]
    cooling = [x for x in found if x.kind == "cooling"]
    assert cooling and 29.5 <= cooling[0].start_s <= 31.0  # the step down at 30 s
    assert cooling[0].max_err_mm > 0.3  # 0.4 mm asked at once, cooling takes seconds
    beyond = [x for x in found if x.kind == "beyond_stroke"]
    assert beyond and beyond[0].start_s == pytest.approx(55.0, abs=0.1), kinds
    assert "falls faster than free cooling" in cooling[0].message()
    assert f"{cooling[0].start_s:.1f}-" in cooling[0].message()
    # a slow sine inside the range has no infeasible stretch after its lead-in
    ok = feasibility(_settings(R.sine(0.45, 0.2, 200.0, 1, 5.0, -90, 30.0)), 0.02)
    assert all(x.end_s < 12.0 for x in ok), [x.message() for x in ok]


@pytest.fixture(scope="module")
def sine_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tracking")
    trk = _run(RECIPE, tmp / "tracking", SHORT)
    pi = _run(_pi_recipe(tmp), tmp / "pi", SHORT)
    return trk, pi


def test_tracking_beats_the_displacement_pi_on_a_slow_sine(sine_runs):
    trk, pi = sine_runs
    ft, fp = analyze_run(trk)["tracking"], analyze_run(pi)["tracking"]
    # preset model (the simulated wire's own constants): figures in docs/tracking.md
    assert ft["rmse_full_mm"] < 0.6 * fp["rmse_full_mm"]
    assert ft["rmse_full_mm"] < 0.015
    for k in ("rmse_rising_mm", "rmse_falling_mm", "max_err_rising_mm", "max_err_falling_mm",
              "reversal_overshoot_mm", "rmse_mm", "max_err_mm", "overshoot_mm"):
        assert ft[k] is not None and ft[k] >= 0
    assert ft["max_err_full_mm"] == pytest.approx(max(ft["max_err_rising_mm"],
                                                      ft["max_err_falling_mm"]))


def test_compare_lines_up_pi_and_tracking_runs(sine_runs):
    from smarig.analysis.compare import compare_runs

    trk, pi = sine_runs
    cmp = compare_runs([pi, trk])
    (imp,) = cmp.improvements
    assert imp["rmse_ratio"] == pytest.approx(
        analyze_run(trk)["tracking"]["rmse_full_mm"] / analyze_run(pi)["tracking"]["rmse_full_mm"],
        abs=2e-3)
    assert imp["rmse_ratio"] < 0.6


def test_tracking_records_the_observer_and_stops_safely(sine_runs):
    trk, _ = sine_runs
    c = trk.columns
    t_c, xi, d_model = c["model_t_c"], c["model_xi"], c["model_disp_mm"]
    assert np.all(np.isfinite(t_c)) and np.all((xi >= 0) & (xi <= 1))
    assert 25 < np.min(t_c) and np.max(t_c) < 110  # plausible wire temperatures, °C
    assert np.max(xi) > 0.7  # the 0.7 mm crest is most of SMA1's stroke
    # the corrected model follows the measured displacement within two laser ADC steps
    # (4.9 µm each) RMS (docs/tracking.md, the observer's gains)
    assert np.sqrt(np.mean((d_model - c["disp_mm"]) ** 2)) < 0.01
    assert np.all(c["sma2_duty_cmd"] == 0)  # one wire tracks, the other stays off
    assert c["sma1_duty_cmd"][-1] == 0 and trk.summary["status"] == "success"
    # the lead-in's first seconds cannot be followed (the wire must reach As first)
    infeasible = [e for e in trk.events if e["kind"] == "infeasible"]
    assert infeasible and "rises faster than full heating allows" in infeasible[0]["detail"]
    assert analyze_run(trk)["tracking"]["infeasible_s"] > 0


def test_an_infeasible_reference_warns_and_completes_safely(tmp_path, capsys):
    from smarig.cli.cmd_run import recipe_warnings

    over = ["controller.reference={kind: staircase, step_s: 15, levels_mm: [0.5, 0.05], "
            "start_s: 5}", "duration_s=110", "controller.cool_s=60"]
    loaded = load_recipe(RECIPE, overrides=over)
    warns = [w for w in recipe_warnings(loaded, PORT) if "infeasible" in w]
    assert any("falls faster than free cooling" in w and "20.0-" in w for w in warns), warns
    run = _run(RECIPE, tmp_path / "fall", over)
    ev = [e for e in run.events if e["kind"] == "infeasible"]
    assert any("cooling" in e["detail"] for e in ev)
    assert run.events[-1]["kind"] == "safe_stop"
    assert run.columns["sma1_duty_cmd"][-1] == 0


def test_model_is_read_from_a_file_never_from_the_sim(tmp_path):
    import yaml

    from smarig.plant import wire_to_dict
    from smarig.runner.closed_loop import tracking_settings

    doc = wire_to_dict(SMA1)
    doc.update(name="mywire", as_c=66.0)
    (tmp_path / "mywire.yaml").write_text(yaml.safe_dump({"base": "sma1", **doc}))
    loaded = load_recipe(RECIPE, overrides=[f"controller.model=file:{tmp_path / 'mywire.yaml'}"])
    st = tracking_settings(loaded)
    assert st.model.as_c == 66.0 and st.model.ambient_c == 24.0
    assert st.idle_compliance_m_n == 0.0  # a fitted file carries the rig in its stroke
    pre = tracking_settings(load_recipe(RECIPE))
    assert pre.model.name == "sma1" and pre.idle_compliance_m_n > 0
    assert math.isclose(pre.pulse_s, 1.1e-3)
    from smarig.errors import RecipeError

    with pytest.raises(RecipeError, match="controller.model"):
        tracking_settings(load_recipe(RECIPE, overrides=["controller.model=file:/nonexistent.yaml"]))


@pytest.mark.slow
def test_a_fitted_model_tracks_a_sine_at_half_the_pi_error(tmp_path):
    """The issue's setting, shortened: the model fitted by smarig fit from a binary and a
    triangle run of the same wire (from the other preset as base, so it is an equivalent
    wire, not the truth), the sim's ambient 3 K above the model's."""
    import subprocess
    import sys

    bench = ROOT / "benchmarks" / "tracking"
    b = _run(bench / "fit_binary.yaml", tmp_path / "bin")
    tri = _run(bench / "fit_triangle.yaml", tmp_path / "tri",
               ["duration_s=200", "controller.segments=[{kind: triangles, peaks: [1.3], "
                "trough: 0.0, slope_per_s: 0.02}]"])
    fit = tmp_path / "fit.yaml"
    cli = [sys.executable, "-m", "smarig", "fit", str(b.path), str(tri.path), "--wire", "sma1",
           "--base", "sma2", "--starts", "1", "--no-figure", "--out", str(fit)]
    r = subprocess.run(cli, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    over = SHORT + [f"controller.model=file:{fit}"]
    trk = _run(RECIPE, tmp_path / "trk", over, port=PORT + "&ambient=27")
    pi = _run(_pi_recipe(tmp_path), tmp_path / "pi", SHORT, port=PORT + "&ambient=27")
    ft, fp = analyze_run(trk)["tracking"], analyze_run(pi)["tracking"]
    # the floor of docs/tracking.md (its table has the measured figures)
    assert ft["rmse_full_mm"] <= 0.5 * fp["rmse_full_mm"]
    assert ft["rmse_full_mm"] <= 0.03


def test_a_reference_beyond_the_stroke_is_not_chased_with_full_heat(tmp_path):
    over = ["controller.reference={kind: step, level_mm: 1.2, duration_s: 40, start_s: 5}",
            "duration_s=130"]
    run = _run(RECIPE, tmp_path / "big", over)
    c, t = run.columns, run.t
    assert any("beyond the model's stroke" in e["detail"] for e in run.events
               if e["kind"] == "infeasible")
    # SMA1 (0.85 mm) is held near the top of its stroke at a moderate duty, not at 255
    # (docs/tracking.md has the measured run)
    assert 0.78 < np.max(c["disp_mm"]) < 0.9
    assert np.mean(c["sma1_duty_cmd"][(t > 20) & (t < 45)]) < 80
    assert np.max(c["model_t_c"]) < 90
