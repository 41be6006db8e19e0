"""The live plot: drawn by its own process, never waited for by the loop."""

from __future__ import annotations

import logging
import sys
import time

import numpy as np
import pytest

from _shared import BINARY
from smarig.cli import main
from smarig.cli.ui.liveplot import LivePlot, interactive_display
from smarig.runner import Snapshot


def _snap(t: float) -> Snapshot:
    return Snapshot(t_s=t, duration_s=60, frames=int(t * 20) + 1, wires=["sma1", "sma2"],
                    states=("heating", "cooling"), r_ohm=(1.5, 1.6), r_ref_ohm=(1.45, None),
                    duties=(255, 0), disp_mm=0.3, ref_mm=None, force_n=3.0)


def _png_ok(path) -> np.ndarray:
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    assert img.shape[:2] == (480, 720)  # 9 x 6 in at 80 dpi
    assert img[..., :3].std() > 0.05  # not a blank canvas
    return img


def test_plot_file_renders_the_run(capsys, tmp_path):
    png = tmp_path / "live.png"
    rc = main(["run", "binary", "--port", "sim://", "--recipe", BINARY, "--out",
               str(tmp_path / "r"), "--duration", "20", "--plot-file", str(png), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0
    assert f"live plot: {png}" in out
    _png_ok(png)
    assert not list(tmp_path.glob("*.tmp.png"))  # written atomically


def test_plot_without_a_display_falls_back_to_the_run_dir(capsys, tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("MPLBACKEND", raising=False)
    assert not interactive_display() or sys.platform != "linux"
    run_dir = tmp_path / "r"
    rc = main(["run", "binary", "--port", "sim://", "--recipe", BINARY, "--out", str(run_dir),
               "--duration", "8", "--plot", "--quiet"])
    assert rc == 0
    assert f"live plot: {run_dir / 'liveplot.png'}" in capsys.readouterr().out
    _png_ok(run_dir / "liveplot.png")


def test_interactive_display_detection(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    assert not interactive_display()
    monkeypatch.setenv("MPLBACKEND", "TkAgg")
    assert interactive_display()
    monkeypatch.delenv("MPLBACKEND")
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert not interactive_display()
    monkeypatch.setenv("DISPLAY", ":0")
    assert interactive_display()


def test_a_stuck_drawer_never_slows_the_loop(tmp_path):
    # a "drawing process" that never reads: the pipe fills, rows are dropped, not waited for
    stuck = [sys.executable, "-c", "import time; time.sleep(30)"]
    lp = LivePlot(png=tmp_path / "x.png", send_every_s=0.0, max_rows=400,
                  max_pending=256 * 1024, command=stuck)
    lp.on_start({"run_dir": str(tmp_path), "wires": ["sma1", "sma2"], "mode": "binary"})
    try:
        n = 30000
        snaps = [_snap(k / 20) for k in range(n)]
        t0 = time.perf_counter()
        worst = 0.0
        for s in snaps:
            t1 = time.perf_counter()
            lp.on_frame(s)
            worst = max(worst, time.perf_counter() - t1)
        mean_us = (time.perf_counter() - t0) / n * 1e6
        assert lp.dropped > 0 and lp.sent_rows > 0
        assert len(lp._pending) <= 256 * 1024 + 64 * 1024
        assert mean_us < 100, mean_us
        assert worst < 0.05, worst  # never blocked on the full pipe
        t0 = time.monotonic()
        lp.on_end({"status": "success", "reason": "test"})  # the end line cannot go: gives up
        assert 1.9 < time.monotonic() - t0 < 3.0  # 2 s for the end line, then no PNG wait
    finally:
        lp.proc.kill()
        lp.proc.wait()


def test_a_drawer_that_dies_is_logged_and_the_run_goes_on(tmp_path, caplog):
    caplog.set_level(logging.WARNING)
    dead = [sys.executable, "-c", "import sys; sys.stdin.close(); sys.exit('no display here')"]
    lp = LivePlot(png=tmp_path / "x.png", send_every_s=0.0, command=dead)
    lp.on_start({"run_dir": str(tmp_path), "wires": ["sma1", "sma2"], "mode": "binary"})
    lp.proc.wait(timeout=10)
    for k in range(200):
        lp.on_frame(_snap(k / 20))
    lp.on_end({"status": "success", "reason": "test"})
    assert lp._dead
    msgs = [r.getMessage() for r in caplog.records]
    assert any("live plot closed" in m and "no display here" in m for m in msgs), msgs
    assert any(m == "live plot process: no display here" for m in msgs), msgs


def _wait_for_display(timeout_s: float = 15.0) -> None:
    """Xvfb names its display before it takes connections: wait until it does."""
    from matplotlib import _c_internal_utils

    end = time.monotonic() + timeout_s
    ok = 0
    while ok < 3:
        assert time.monotonic() < end, "Xvfb did not take connections"
        ok = ok + 1 if _c_internal_utils.display_is_valid() else 0
        time.sleep(0.1)


@pytest.mark.slow
def test_plot_window_on_a_virtual_display(tmp_path, monkeypatch):
    """With a display the drawing process opens a window (TkAgg on Xvfb here), keeps
    drawing while rows stream in, and keeps the window open after the run."""
    import os
    import shutil
    import subprocess

    import pytest

    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb not installed (apt-get install xvfb)")
    r, w = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1024x768x24",
                             "-nolisten", "tcp"], pass_fds=(w,), stderr=subprocess.DEVNULL)
    os.close(w)
    try:
        got = b""
        while not got.endswith(b"\n"):  # Xvfb writes the number, then the newline:
            chunk = os.read(r, 16)     # closing early would kill it (EPIPE)
            if not chunk:
                break
            got += chunk
        os.close(r)
        display = got.decode().strip()
        assert display.isdigit()
        monkeypatch.setenv("DISPLAY", f":{display}")
        _wait_for_display()
        monkeypatch.delenv("MPLBACKEND", raising=False)
        assert interactive_display()
        lp = LivePlot(send_every_s=0.05)
        lp.on_start({"run_dir": str(tmp_path), "wires": ["sma1", "sma2"], "mode": "binary"})
        assert lp.target == "window"
        try:
            for k in range(300):
                lp.on_frame(_snap(k / 20))
                time.sleep(0.005)
            time.sleep(1.5)
            assert lp.proc.poll() is None, "the window process died while drawing"
            lp.on_end({"status": "success", "reason": "test"})
            time.sleep(1.0)
            assert lp.proc.poll() is None, "the window must stay open after the run"
            assert lp.dropped == 0 and lp.sent_rows == 300
            assert not list(tmp_path.glob("*.png"))  # drawn in the window, not to a file
        finally:
            lp.proc.kill()
            lp.proc.wait()
        assert lp.child_errors() == ""
    finally:
        xvfb.kill()
        xvfb.wait()
