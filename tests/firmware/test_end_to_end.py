"""``smarig run binary`` through the real firmware in simavr, against the same run on sim://.

Tolerance (docs/firmware.md): the heating part of the cycle (stroke start,
stroke while heating, maximum displacement) must agree within 0.2 s and
0.03 mm. The cooling figures are not compared: the plant's cooling branch
depends on how the measurement pulse is folded into its steps, and the two
backends fold it differently (reported as a known limit).
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.firmware

ROOT = Path(__file__).resolve().parents[2]


def _run(url: str, out: Path) -> dict:
    pytest.importorskip("smarig.cli")
    res = subprocess.run(
        [sys.executable, "-m", "smarig", "run", "binary", "--port", url,
         "--recipe", str(ROOT / "configs" / "binary.yaml"), "--out", str(out), "--quiet",
         "--duration", "20"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
    )
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    rows = list(csv.DictReader((out / "frames.csv").open()))
    summary = json.loads((out / "summary.json").read_text())
    t = np.array([float(r["t_s"]) for r in rows])
    d = np.array([float(r["disp_mm"]) for r in rows])
    duty = np.array([float(r["sma1_duty"]) for r in rows])
    return {"summary": summary, "t": t, "disp": d, "duty": duty}


def _stroke_start(t, d, heat_on):
    """First time after heating on that the displacement exceeds 10 % of its maximum."""
    i = np.flatnonzero((t > heat_on) & (d > 0.1 * d.max()))
    return t[i[0]]


def test_binary_cycle_matches_sim(tmp_path):
    a = _run("avrsim://?wires=sma1&seed=1", tmp_path / "avrsim")
    b = _run("sim://?wires=sma1&seed=1", tmp_path / "sim")
    for r in (a, b):
        assert r["summary"]["status"] == "success"
        assert r["summary"]["bad_frames"] == 0
        assert r["summary"]["frames"] == pytest.approx(401, abs=1)
    # the same heating command reached the wire: 5 s at 255 from t = 5 s
    for r in (a, b):
        on = r["t"][r["duty"] == 255]
        assert on.min() == pytest.approx(5.0, abs=0.06) and on.max() == pytest.approx(10.0, abs=0.06)
    assert _stroke_start(a["t"], a["disp"], 5.0) == pytest.approx(
        _stroke_start(b["t"], b["disp"], 5.0), abs=0.2)
    assert a["disp"].max() == pytest.approx(b["disp"].max(), abs=0.03)
    # before heating and through the heating both traces agree sample by sample
    heat = (a["t"] > 1) & (a["t"] < 10.5)
    n = min(len(a["t"]), len(b["t"]))
    assert np.max(np.abs(a["disp"][:n][heat[:n]] - b["disp"][:n][heat[:n]])) < 0.05
