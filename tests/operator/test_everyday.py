"""The everyday tools: the end-of-run summary, smarig runs, smarig recipes."""

from __future__ import annotations

import json
import re

import pytest

from _shared import BINARY, ROOT
from smarig.cli import main

PRDFC = str(ROOT / "configs" / "prdfc_step.yaml")


@pytest.fixture(scope="module")
def runs_dir(tmp_path_factory):
    """Three runs on sim://: binary 90 s, binary 40 s (too short for figures), PRDFC step."""
    import contextlib
    import io

    d = tmp_path_factory.mktemp("runs")
    outs = {}
    for name, argv in {
        "b90": ["run", "binary", "--port", "sim://", "--recipe", BINARY],
        "b40": ["run", "binary", "--port", "sim://", "--recipe", BINARY, "--duration", "40"],
        "pd": ["run", "prdfc", "--port", "sim://", "--recipe", PRDFC],
    }.items():
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = main([*argv, "--out", str(d / name), "--quiet"])
        outs[name] = (rc, buf.getvalue())
    return d, outs


def test_end_of_run_prints_the_analyze_headline(runs_dir):
    d, outs = runs_dir
    rc, out = outs["b90"]
    assert rc == 0
    m = re.search(
        r"sma1: cycle (\d+\.\d) s \(T_ab (\d\.\d\d), T_bc (\d\.\d\d), T_cd "
        r"(\d+\.\d\d), T_df (\d+\.\d\d) s\), stroke (\d\.\d{3}) mm",
        out,
    )
    assert m, out
    # the same numbers as smarig analyze --json (one code path)
    main(["analyze", str(d / "b90"), "--json"])
    assert f"next: smarig analyze {d / 'b90'}; smarig plot {d / 'b90'}; smarig report" in out
    cycle, tab, tbc, tcd, tdf, stroke = map(float, m.groups())
    assert 45 < cycle < 65 and 0.5 < stroke < 1.2  # a 5 s SMA1 pulse (thesis 54 s, 0.84 mm)
    assert cycle == pytest.approx(tab + tbc + tcd + tdf, abs=0.1)


def test_end_of_run_of_a_too_short_run_says_why_and_how_long(runs_dir):
    rc, out = runs_dir[1]["b40"]
    assert rc == 0  # the run itself succeeded
    assert "no cycle figures: cycle_figures: trace ends before the tail is flat" in out
    assert "the run lasted 40 s: the wire had not finished extending; run at least 80 s" in out
    assert "--duration 80" in out


def test_end_of_run_of_a_tracking_run(runs_dir):
    rc, out = runs_dir[1]["pd"]
    assert rc == 0
    m = re.search(r"tracking: RMSE (\d\.\d{3}) mm, max error (\d\.\d{3}) mm", out)
    assert m, out
    assert 0 < float(m.group(1)) < float(m.group(2))


def test_analyze_of_a_tracking_run_is_quiet(runs_dir, capsys):
    d, _ = runs_dir
    assert main(["analyze", str(d / "pd")]) == 0
    cap = capsys.readouterr()
    assert "skipped:" not in cap.out and "WARNING" not in cap.err and "T_ab s" not in cap.out
    assert cap.out.count("tracking: rmse_mm") == 1
    assert main(["analyze", str(d / "pd"), "--cycles"]) == 0
    assert "skipped:" in capsys.readouterr().out


def test_runs_lists_filters_and_json(runs_dir, capsys):
    d, _ = runs_dir
    assert main(["runs", str(d)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].split()[:4] == ["start", "(UTC)", "mode", "port"]
    assert len(lines) == 4  # header + 3 runs (the failed open left nothing)
    assert re.search(r"binary\s+sim://\?wires=sma1\s+success\s+90\.0 s\s+cycle \d+\.\d s", out)
    assert re.search(r"prdfc\s+sim://\S+\s+success\s+\d+\.\d s\s+RMSE \d\.\d{3} mm", out)
    assert main(["runs", str(d), "--mode", "prdfc", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["mode"] for r in rows] == ["prdfc"] and rows[0]["figure"].startswith("RMSE ")
    assert main(["runs", str(d), "--status", "failed"]) == 0
    assert "no runs in" in capsys.readouterr().out
    assert main(["runs", str(d), "--since", "1h", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)) == 3
    assert main(["runs", str(d), "--since", "2099-01-01", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == []
    assert main(["runs", str(d), "--since", "yesterday"]) == 2


def test_recipes_lists_configs_with_mode_and_description(capsys):
    assert main(["recipes", str(ROOT / "configs")]) == 0
    out = capsys.readouterr().out
    assert re.search(r"binary\.yaml\s+binary\s+90 s\s+SMA1 binary heating", out)
    assert "phase_resistances" not in out  # a fragment, in configs/rigs/
    assert main(["recipes", str(ROOT / "configs"), "--mode", "prdfc", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert sorted(r["path"].rsplit("/", 1)[1] for r in rows) == [
        "prdfc_ramp.yaml",
        "prdfc_square.yaml",
        "prdfc_step.yaml",
    ]
    assert all(r["description"] for r in rows)


def test_run_without_recipe_names_the_recipes_of_the_mode(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no configs/ here: the source tree's are used
    assert main(["run", "prdfc", "--port", "sim://", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "no --recipe given and no configs/prdfc.yaml; prdfc recipes:" in err
    assert "prdfc_step.yaml" in err


def test_bench_says_what_a_shortfall_means_and_check_fails_it(capsys, monkeypatch):
    import smarig.bench
    from smarig.cli.cmd_bench import MEANING, TARGETS

    assert set(TARGETS) <= set(MEANING), "every bench target says what missing it means"

    figures = {
        "loop_speedup": 120.0,
        "loop_wires": 2,
        "loop_frames": 201,
        "frame_p50_ms": 0.1,
        "frame_p99_ms": 0.3,
        "parse_us_per_frame": 50.0,
        "plant_speedup": 2000.0,
        "batch_wire_seconds_per_s": 2e6,
        "batch_wire_seconds_per_s_threads": 2e6,
        "rig_loop_speedup": 3e4,
        "loop_ratio_vs_lumped": 1.1,
    }
    monkeypatch.setattr(smarig.bench, "run_all", lambda duration: dict(figures))
    assert main(["bench"]) == 0
    out = capsys.readouterr().out
    assert "loop_speedup" in out and "NOT met" in out
    assert "not met: loop_speedup: simulated runs take longer in wall time" in out
    assert "not met: plant_speedup" not in out
    assert "what to do: these are this machine's figures" in out and "--check exits 1" in out
    assert main(["bench", "--check"]) == 1
    capsys.readouterr()
    figures["loop_speedup"] = 400.0
    assert main(["bench", "--check"]) == 0
    assert "what to do" not in capsys.readouterr().out


def test_compare_png_goes_beside_the_runs(runs_dir, capsys, monkeypatch, tmp_path):
    d, _ = runs_dir
    monkeypatch.chdir(tmp_path)
    assert main(["compare", str(d / "b90"), str(d / "b90")]) == 0
    out = capsys.readouterr().out
    png = d / "compare-b90-vs-b90.png"
    assert f"figure: {png}" in out and png.stat().st_size > 10_000
    assert not list(tmp_path.iterdir())  # nothing in the working directory


def test_plot_shows_progress_and_closed_loop_phase_resistances(runs_dir, capsys):
    import yaml

    from smarig.plots import used_phase_resistances
    from smarig.record import read_run

    d, _ = runs_dir
    from smarig.analysis.runs import analyze_run

    assert main(["plot", str(d / "pd")]) == 0
    err = capsys.readouterr().err
    # the R-displacement loop is drawn when the analysis finds a heating cycle in the
    # PRDFC run (one of sma2's, or none, depending on the hold duties of the fragment)
    loop = ["r_disp_loop.png"] if analyze_run(read_run(d / "pd")).get("cycles") else []
    assert re.findall(r"plot \[\s*\d+\.\d s\] drawing (\S+)", err) == [
        "timeseries.png",
        "states.png",
        *loop,
    ]
    used = used_phase_resistances(read_run(d / "pd"))
    # configs/prfc.yaml takes them from its rig fragment
    ref = yaml.safe_load((ROOT / "configs/rigs/sim-sma.yaml").read_text())["commissioned"]
    assert sorted(used) == ["sma1", "sma2"]
    assert used["sma2"].r_ms_ohm == ref["sma2"]["phase_resistances"]["r_ms_ohm"]
    assert used_phase_resistances(read_run(d / "b90")) == {}


def test_run_help_says_what_each_mode_does(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    for mode, words in (
        ("binary", "on-off heating"),
        ("profile", "open-loop"),
        ("prfc", "phase resistance feedback"),
        ("prdfc", "displacement tracking"),
        ("displacement", "plain displacement PI"),
    ):
        assert f"{mode}: {words}" in out, mode


def test_analyze_of_a_profile_run_points_at_plot(tmp_path, capsys):
    out = tmp_path / "p"
    assert (
        main(
            [
                "run",
                "profile",
                "--port",
                "sim://",
                "--recipe",
                str(ROOT / "configs" / "profile_ch6.yaml"),
                "--duration",
                "60",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "profile: max displacement" in printed and "next: smarig plot" in printed
    assert "smarig analyze" not in printed  # analyze always refuses a waveform
    assert main(["analyze", str(out)]) == 4
    assert "a profile run has no binary cycles" in capsys.readouterr().err


def test_fit_prints_its_progress_once(runs_dir, capsys, monkeypatch, tmp_path):
    # the optimiser itself is replaced (its speed is benchmarks' business): it logs as
    # smarig.fit.core does after each start, then gives up
    import logging

    import smarig.fit
    from smarig.fit import FitError

    def fake_fit(data, base, free, **kw):
        logging.getLogger("smarig.fit.core").info("start 0: cost 12.5 after 9 evaluations")
        raise FitError("stopped by the test")

    monkeypatch.setattr(smarig.fit, "fit", fake_fit)
    d, _ = runs_dir
    rc = main(["fit", str(d / "b90"), "--base", "sma1", "--out", str(tmp_path / "w.yaml")])
    assert rc == 4
    err = capsys.readouterr().err
    lines = re.findall(r"^fit \[\s*\d+\.\d s\] (.*)$", err, re.M)
    assert any("wire sma1, 1801 frames" in x for x in lines), err
    assert any(x.startswith("fitting ") and "1 run(s), 2 optimiser start(s)" in x for x in lines)
    assert lines.count("start 0: cost 12.5 after 9 evaluations") == 1
    assert "INFO smarig.fit" not in err  # not printed a second time by the root handler
    assert logging.getLogger("smarig.fit").propagate  # restored
