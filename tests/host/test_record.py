import json
import os
import subprocess
import sys
import textwrap

import numpy as np

from smarig.record import RunWriter, frame_columns, read_run


def test_columns_follow_the_documented_order():
    cols = frame_columns(["sma1", "sma2"])
    assert cols[:4] == ["t_s", "seq", "device_ms", "flags"]
    assert "sma1_r_ohm" in cols and "sma2_duty_cmd" in cols
    assert cols[-6:] == ["disp_counts", "disp_mm", "load_counts", "force_n", "ref_mm", "state"]


def test_write_read_roundtrip(tmp_path):
    w = RunWriter(tmp_path / "run", ["a"])
    w.write_meta({"mode": "binary", "recipe": {"duration_s": 1}})
    n = len(w.columns)
    for i in range(5):
        row = [i * 0.05, i, 1000 + 50 * i, 2] + [1] * (n - 4)
        row[w.columns.index("a_state")] = "heating"
        row[w.columns.index("a_r_ref_ohm")] = None
        row[w.columns.index("state")] = "x"
        w.row(row)
    w.event(0.1, "a", "heat_on")
    w.close({"status": "success", "frames": 5})
    run = read_run(tmp_path / "run")
    assert run.wires == ["a"] and run.mode == "binary"
    assert np.allclose(run.t, [0, 0.05, 0.1, 0.15, 0.2])
    assert list(run.wire("a", "state")) == ["heating"] * 5
    assert np.isnan(run.wire("a", "r_ref_ohm")).all()
    assert run.events[0]["kind"] == "heat_on" and run.events[0]["t_s"] == 0.1
    assert json.loads((tmp_path / "run/summary.json").read_text())["frames"] == 5


def test_sigkill_leaves_readable_frames(tmp_path):
    """A writer killed with SIGKILL mid-run loses at most its last second."""
    code = textwrap.dedent(
        f"""
        import time, sys
        from smarig.record import RunWriter
        w = RunWriter({str(tmp_path / 'run')!r}, ["a"], flush_s=0.2)
        n = len(w.columns)
        i = 0
        t0 = time.monotonic()
        while True:
            w.row([i * 0.05, i] + [0] * (n - 2))
            i += 1
            if i == 50:
                print("ready", flush=True)
            time.sleep(0.001)
        """
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=env)
    assert p.stdout.readline().strip() == b"ready"
    import time

    time.sleep(1.0)
    p.kill()
    p.wait()
    run = read_run(tmp_path / "run")
    assert len(run.t) >= 50
    assert np.all(np.diff(run.columns["seq"]) == 1)
