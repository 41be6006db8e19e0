"""Runs shared by the report tests: binary, PRFC (two cycles), PRDFC step, and a run
that failed before its first frame (run.yaml and summary.json as the runner writes them
when the device answers nothing, frames.csv with its header only)."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def make_runs(d: Path) -> dict[str, Path]:
    from smarig.cli import main

    c = ROOT / "configs"
    runs = {
        "binary": ["run", "binary", "--port", "sim://", "--recipe", str(c / "binary.yaml")],
        "prfc": [
            "run",
            "prfc",
            "--port",
            "sim://",
            "--recipe",
            str(c / "prfc.yaml"),
            "--set",
            "controller.cycles=2",
        ],
        "prdfc": ["run", "prdfc", "--port", "sim://", "--recipe", str(c / "prdfc_step.yaml")],
    }
    out = {}
    for name, argv in runs.items():
        with contextlib.redirect_stdout(io.StringIO()):
            assert main([*argv, "--out", str(d / name), "--quiet"]) == 0, name
        out[name] = d / name
    failed = d / "failed"
    failed.mkdir()
    shutil.copy(out["binary"] / "run.yaml", failed / "run.yaml")
    header = (out["binary"] / "frames.csv").read_text().splitlines()[0]
    (failed / "frames.csv").write_text(header + "\n")
    (failed / "events.csv").write_text("t_s,wire,kind,detail\n")
    (failed / "summary.json").write_text(
        json.dumps(
            {
                "status": "failed",
                "reason": "/dev/ttyACM0: no hello from the device within 2 s",
                "frames": 0,
                "bad_frames": 0,
                "duration_s": 0.0,
                "duties_zeroed": True,
            }
        )
    )
    out["failed"] = failed
    return out
