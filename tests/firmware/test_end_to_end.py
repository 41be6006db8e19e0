"""``smarig run binary`` through the real firmware in simavr, against the same run on sim://.

Both runs use configs/binary.yaml (SMA1, 5 V for 5 s from t = 5 s), lengthened
to 80 s so the cooling tail is flat, and ``smarig analyze --json``.

Documented tolerance (docs/firmware.md): heating latency T_ab and stroke time
T_bc within 0.15 s (three samples), cooling latency T_cd within 0.6 s,
maximum displacement within 0.02 mm, heating energy within 2 %. The
extension time T_df (and so the cycle time) is not compared: ``sim://``
steps the plant in pieces too long for its cooling branch to converge (see
test_plant_coupling.py), so its T_df comes out about 13 s longer.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from _shared import ROOT

pytestmark = pytest.mark.firmware

DURATION_S = 80


def _smarig(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "smarig", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
    )


def _run_and_analyze(url: str, out: Path) -> tuple[dict, dict]:
    pytest.importorskip("smarig.cli")
    res = _smarig(
        "run",
        "binary",
        "--port",
        url,
        "--recipe",
        str(ROOT / "configs" / "binary.yaml"),
        "--out",
        str(out),
        "--quiet",
        "--duration",
        str(DURATION_S),
    )
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    res = _smarig("analyze", str(out), "--json")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    doc = json.loads(res.stdout)
    assert len(doc["cycles"]) == 1, doc
    return summary, doc["cycles"][0]


def test_binary_cycle_figures_match_sim(tmp_path):
    sa, a = _run_and_analyze("avrsim://?wires=sma1&seed=1", tmp_path / "avrsim")
    sb, b = _run_and_analyze("sim://?wires=sma1&seed=1", tmp_path / "sim")
    for s in (sa, sb):
        assert s["status"] == "success" and s["bad_frames"] == 0
        assert s["frames"] == pytest.approx(DURATION_S * 20 + 1, abs=1)
    assert (a["heat_on_s"], a["heat_off_s"]) == (b["heat_on_s"], b["heat_off_s"]) == (5.0, 10.0)
    assert a["T_ab_s"] == pytest.approx(b["T_ab_s"], abs=0.15)
    assert a["T_bc_s"] == pytest.approx(b["T_bc_s"], abs=0.15)
    assert a["T_cd_s"] == pytest.approx(b["T_cd_s"], abs=0.6)
    assert a["max_disp_mm"] == pytest.approx(b["max_disp_mm"], abs=0.02)
    assert a["energy_j"] == pytest.approx(b["energy_j"], rel=0.02)
