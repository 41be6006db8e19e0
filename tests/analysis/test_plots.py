"""PNG figures: real images of the expected size, and ``smarig plot --follow`` on a run being written."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from simruns import trace_run
from test_plant_runs import major_heat_s

from smarig.plant import Rig
from smarig.plant.experiments import binary_cycle, run_schedule, triangle_volts
from smarig.plots import plot_run
from smarig.record import RunWriter, read_run

SRC = Path(__file__).resolve().parents[2] / "src"


def assert_png(path: Path, size: tuple[int, int]) -> None:
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.size == size
        px = np.asarray(im.convert("L"), dtype=float)
    assert px.std() > 10.0  # drawn content, not a blank canvas


@pytest.fixture(scope="module")
def two_wire_run(tmp_path_factory):
    """sma1 heated, then sma2: a binary run with both wires' loops."""
    rig = Rig.from_presets(["sma1", "sma2"], ambient_c=24.0, seed=5, noise=True)
    h1, h2 = major_heat_s("sma1"), major_heat_s("sma2")
    on2 = 100.0

    def duties(t: float) -> list[float]:
        return [
            1.0 if 5.0 - 1e-9 <= t < 5.0 + h1 - 1e-9 else 0.0,
            1.0 if on2 - 1e-9 <= t < on2 + h2 - 1e-9 else 0.0,
        ]

    tr = run_schedule(rig, duties, 200.0)
    ev = [
        (5.0, "sma1", "heat_on"),
        (5.0 + h1, "sma1", "heat_off"),
        (on2, "sma2", "heat_on"),
        (on2 + h2, "sma2", "heat_off"),
    ]
    d = trace_run(tmp_path_factory.mktemp("plots") / "run", tr, ["sma1", "sma2"], ev)
    return read_run(d)


def test_binary_figures(two_wire_run, tmp_path):
    paths = {p.name: p for p in plot_run(two_wire_run, tmp_path)}
    assert set(paths) == {"timeseries.png", "states.png", "r_disp_loop.png"}
    assert_png(paths["timeseries.png"], (1000, 900))
    assert_png(paths["r_disp_loop.png"], (1200, 500))  # one panel per wire
    with Image.open(paths["states.png"]) as im:
        assert im.size[0] == 1000 and im.size[1] > 150


def test_profile_loops(tmp_path):
    rig = Rig.from_presets(["ch6"], seed=2, noise=True)
    peaks, slope = (2.0, 1.6), 0.05
    tr = run_schedule(
        rig, lambda t: [triangle_volts(peaks, slope, t) / 5.0], 2 * sum(peaks) / slope + 20
    )
    d = trace_run(tmp_path / "run", tr, ["ch6"], [])
    (tmp_path / "run" / "run.yaml").write_text("mode: profile\n")
    paths = {p.name: p for p in plot_run(read_run(d), tmp_path / "png")}
    assert "v_disp_loops.png" in paths and "r_disp_loop.png" not in paths
    assert_png(paths["v_disp_loops.png"], (650, 500))


@pytest.mark.slow
def test_follow_redraws_until_summary(tmp_path):
    """plot --follow draws from a run directory another process is still writing, and ends with it."""
    rig = Rig.from_presets(["sma1"], ambient_c=24.0, seed=1, noise=True)
    tr = binary_cycle(rig, 0, 3.0, pre_s=2.0, post_s=10.0)
    run_dir = tmp_path / "live"
    w = RunWriter(run_dir, ["sma1"], flush_s=0.0)
    w.write_meta({"mode": "binary"})
    cols = len(w.columns)
    env = dict(os.environ, PYTHONPATH=str(SRC))
    proc = subprocess.Popen(
        [sys.executable, "-m", "smarig", "plot", str(run_dir), "--follow", "--interval", "0.2"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        png = run_dir / "plots" / "timeseries.png"
        first_mtime = None
        for i, t in enumerate(tr.t_s):
            row = [t, i, int(t * 1000), 0] + [0] * (cols - 4)
            row[11] = row[10] = 1.5  # r_raw_ohm, r_ohm
            row[cols - 5] = tr.disp_mm[i] - tr.disp_mm[0]
            w.row(row)
            if i % 40 == 0:
                time.sleep(0.1)
            if first_mtime is None and png.exists():
                first_mtime = png.stat().st_mtime
        deadline = time.monotonic() + 20
        while first_mtime is None and time.monotonic() < deadline:
            time.sleep(0.1)
            first_mtime = png.stat().st_mtime if png.exists() else None
        assert first_mtime is not None, "no figure while the run was being written"
        w.close({"status": "success"})
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "redrawn" in out
    assert png.stat().st_mtime >= first_mtime
    assert_png(png, (1000, 900))



def _save_many(path: str) -> int:
    from smarig.plots.common import new_figure, save

    for k in range(10):
        fig = new_figure(3, 2)
        fig.add_subplot().plot([0, k])
        save(fig, path)
    return 0


@pytest.mark.slow
def test_figures_written_at_once_to_one_path_do_not_collide(tmp_path):
    # Two `smarig compare` in one directory write compare.png at the same time: each
    # save uses its own temporary file, so both succeed and one whole PNG remains.
    import multiprocessing as mp

    out = tmp_path / "compare.png"
    with mp.get_context("fork").Pool(4) as pool:
        assert pool.map(_save_many, [str(out)] * 4) == [0] * 4
    assert [p.name for p in tmp_path.iterdir()] == ["compare.png"]
    with Image.open(out) as im:
        assert im.format == "PNG"
    assert out.stat().st_mode & 0o044 == 0o044  # readable by the lab, not mkstemp's 0600
