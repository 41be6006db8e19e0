"""smarig sweep on sim:// end to end: runs on the fast path (by default), analysed as analyze does.

The must-show case (slow): a 3 x 3 x 4 PRFC sweep, heating time x ambient x noise seeds,
run with --jobs 2 and with --dask local (2 workers), gives identical tables. The
runs are shortened to two PRFC cycles per wire (controller.cycles=2) and the ambient
kept at 20-24 °C (warmer ambients cool so slowly that the binary baselines run
again longer) and SMA1's heating time at 4-5 s, inside its heat budget (PRFC
re-heats a wire from its warm hold, so 5.5 s and 6 s trip the budget by design): 36 points of one
PRFC run and two binary baselines each. Full-length
runs are the benchmark's (benchmarks/sweep_bench.py). Values are not asserted: the
plant is being recalibrated; the tests assert structure and equality.
"""

from __future__ import annotations

import json
import os
import time

import pytest

from _shared import CONFIGS, ROOT
from smarig.cli import main
from smarig.sweep import SweepDir, read_table


@pytest.fixture(scope="module")
def binary_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("binsweep") / "sw"
    code = main(["sweep", str(CONFIGS / "binary.yaml"), "--mode", "binary",
                 "--grid", "controller.heat_s=4", "--grid", "sma1.af_c=79,82",
                 "--grid", "duration_s=100", "--seeds", "1", "--jobs", "1", "--keep-runs",
                 "--out", str(out), "--quiet"])
    assert code == 0
    return out


def _analyze_json(run_dir, capsys):
    capsys.readouterr()
    assert main(["analyze", str(run_dir), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_table_rows_are_analyze_json_flattened(binary_sweep, capsys):
    t = read_table(binary_sweep / "table.parquet")
    assert sorted(t["point"]) == [0, 1]
    for i, p in enumerate(t["point"]):
        doc = _analyze_json(binary_sweep / "runs" / f"{p:06d}" / "main" / "run", capsys)
        assert t["run"][i] == f"runs/{p:06d}/main/run"
        assert t["mode"][i] == doc["mode"] and t["status"][i] == doc["status"] == "success"
        (cyc,) = doc["cycles"]
        assert t["cycle"][i] == 0
        for k, v in cyc.items():
            assert t[k][i] == v, k
        assert doc["tracking"] == {} and t["tracking.rmse_mm"][i] is None
        assert t["n_skipped"][i] == len(doc["skipped"]) == 0


def test_a_wire_parameter_reaches_the_simulated_wire(binary_sweep):
    t = read_table(binary_sweep / "table.parquet")
    by_af = {t["sma1.af_c"][i]: i for i in range(len(t["point"]))}
    assert set(by_af) == {79, 82}
    for p, af in ((t["point"][by_af[a]], a) for a in (79, 82)):
        point = SweepDir(binary_sweep).read_record(p)
        assert f"file:{binary_sweep}/runs/{p:06d}/main/presets/sma1.yaml" in point["port"]
        text = (binary_sweep / "runs" / f"{p:06d}" / "main" / "presets" / "sma1.yaml").read_text()
        assert f"af_c: {af}" in text
    # a wire that must reach a higher Af in the same 4 s heating contracts less
    assert t["max_disp_mm"][by_af[82]] < t["max_disp_mm"][by_af[79]]


def test_the_sweep_writes_points_plots_and_a_summary(binary_sweep):
    sd = SweepDir(binary_sweep)
    assert [p["sma1.af_c"] for p in sd.points()] == [79, 82]
    assert (binary_sweep / "plots" / "figures_vs_sma1_af_c.png").stat().st_size > 1000
    html = (binary_sweep / "summary.html").read_text()
    assert "2 of 2 points done" in html and "figures_vs_sma1_af_c.png" in html


def test_a_bad_value_is_refused_before_any_run(tmp_path, capsys):
    code = main(["sweep", str(CONFIGS / "binary.yaml"), "--grid", "sma1.af_c=79,50",
                 "--out", str(tmp_path / "sw")])
    assert code == 2
    err = capsys.readouterr().err
    assert "sma1.af_c=50" in err and "as_c < af_c" in err
    assert not (tmp_path / "sw").exists()
    code = main(["sweep", str(CONFIGS / "binary.yaml"), "--grid", "controller.heat_s=4,fast",
                 "--out", str(tmp_path / "sw")])
    assert code == 2 and "controller.heat_s" in capsys.readouterr().err


PRFC_GRID = ["--grid", "controller.heating.heat_s_per_wire.sma1=4:5:0.5",
             "--grid", "ambient=20:24:2", "--grid", "controller.cycles=2", "--seeds", "1:4"]


@pytest.fixture(scope="module")
def prfc_sweeps(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("prfcsweep")
    out = {}
    # the plots and summary are the coordinator's, whatever the backend: drawn once (jobs)
    for name, backend in (("jobs", ["--jobs", "2"]), ("dask", ["--dask", "local", "--no-plots"])):
        d = tmp / name
        t0 = time.monotonic()
        assert main(["sweep", str(CONFIGS / "prfc.yaml"), "--mode", "prfc", *PRFC_GRID,
                     *backend, "--out", str(d), "--quiet"]) == 0
        print(f"3 x 3 x 4 PRFC sweep, {name}: {time.monotonic() - t0:.1f} s, load "
              f"{os.getloadavg()[0]:.1f}")
        out[name] = d
    return out


def _rows(path):
    t = read_table(path)
    cols = list(t)
    rows = sorted(zip(*(t[c] for c in cols), strict=True),
                  key=lambda r: tuple("" if v is None else str(v) for v in r))
    return cols, rows


@pytest.mark.slow
@pytest.mark.timeout(3600)  # the fixture's two sweeps: 86 s at load 4-7 (fast path)
def test_prfc_3x3x4_jobs_and_dask_give_identical_tables(prfc_sweeps):
    for name in ("table.parquet", "robustness.parquet"):
        a, b = _rows(prfc_sweeps["jobs"] / name), _rows(prfc_sweeps["dask"] / name)
        assert a[0] == b[0]
        assert a[1] == b[1], name


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_prfc_sweep_has_every_point_both_wires_and_a_robustness_map(prfc_sweeps):
    d = prfc_sweeps["jobs"]
    t = read_table(d / "table.parquet", ["point", "wire", "status", "cycle"])
    assert sorted(set(t["point"])) == list(range(36))
    for p in range(36):
        wires = {w for q, w in zip(t["point"], t["wire"], strict=True) if q == p}
        assert wires == {"sma1", "sma2"}, p
    rob = read_table(d / "robustness.parquet")
    assert len(rob["point"]) == 72 and set(rob["wire"]) == {"sma1", "sma2"}
    for meets, why, gain in zip(rob["meets"], rob["why"], rob["gain_pct"], strict=True):
        assert isinstance(meets, bool) and gain is not None
        assert (why == "") == meets  # a failing point always says why
    assert (d / "plots" / "map_controller_heating_heat_s_per_wire_sma1_ambient.png").exists()
    assert "Robustness" in (d / "summary.html").read_text()


@pytest.mark.slow
def test_ctrl_c_on_a_pool_keeps_the_finished_points_and_the_same_command_resumes(tmp_path):
    import signal
    import subprocess
    import sys

    out = tmp_path / "sw"
    args = ["sweep", str(CONFIGS / "binary.yaml"), "--grid", "controller.heat_s=2:5:1",
            "--grid", "duration_s=60", "--seeds", "1:3", "--jobs", "2", "--batch", "1",
            "--out", str(out), "--quiet", "--no-plots",
            # through the port: slow enough per point for the interrupt to land mid-sweep
            # (on the fast path the 12 points can finish before it)
            "--via-port"]
    proc = subprocess.Popen([sys.executable, "-m", "smarig", *args], cwd=ROOT,
                            start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while len(SweepDir(out).done()) < 2 and time.monotonic() - t0 < 240:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "resume with the same command" in err
    kept = SweepDir(out).done()
    assert 2 <= len(kept) < 12
    t = read_table(out / "table.parquet", ["point"])
    assert sorted(set(t["point"])) == sorted(kept)
    assert main(args) == 0
    t = read_table(out / "table.parquet", ["point", "status"])
    assert sorted(t["point"]) == list(range(12)) and set(t["status"]) == {"success"}
