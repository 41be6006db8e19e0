"""Byte-identity check of recorded runs: sha256 of what a fixed-seed ``sim://`` run writes.

    PYTHONPATH=src python3 benchmarks/byte_identity.py [--out DIR] [--json FILE]
        [--only prfc,prdfc,binary] [--compare FILE]

Runs, each through ``python -m smarig run ... --quiet`` on ``sim://?seed=<seed>``:

- ``prfc``: configs/prfc.yaml for 300 s (seed 1),
- ``prdfc``: configs/prdfc_step.yaml for 200 s (its whole programme) (seed 2),
- ``binary``: configs/binary.yaml for 90 s (seed 3),
- ``synth``: :func:`smarig.fit.synth.synth_run` of preset sma1, 5 V for 5 s from 5 s, 60 s
  (seed 4; the fit's synthetic run directory, no serial link),

and prints, per run, the sha256 of ``frames.csv`` and ``events.csv``, and of
``run.yaml`` and ``summary.json`` with the keys that name the wall clock or the
run directory left out (``start_time``, ``end_time``, ``wall_s``, ``command``,
``run_dir``, and ``record.last_complete_row_t_s`` is kept: it is device time).
Everything else in those files is a function of the recipe, the seed and the code.

A refactoring that must not change behaviour runs this before and after and
compares (``--json before.json`` then ``--compare before.json``: exit status 1 and
the differing files named when any hash differs). The hashes are not portable
across machines or library versions (floating-point results of numpy/scipy may
differ in the last bit), so compare two runs made on the same machine.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent

#: name -> (mode, recipe, duration_s, seed)
RUNS: dict[str, tuple[str, str, float, int]] = {
    "prfc": ("prfc", "configs/prfc.yaml", 300.0, 1),
    "prdfc": ("prdfc", "configs/prdfc_step.yaml", 200.0, 2),
    "binary": ("binary", "configs/binary.yaml", 90.0, 3),
}

#: The synthetic run (no serial link): a script run in a fresh interpreter.
SYNTH = """
import sys
from smarig.fit.synth import binary_duty, synth_run
from smarig.plant import RigParams, preset
synth_run(sys.argv[1], preset("sma1"), RigParams(), binary_duty(5.0, 5.0), 60.0, seed=4,
          preset_name="sma1")
"""

#: Keys that depend on the wall clock or on where the run was written.
VOLATILE = {"start_time", "end_time", "wall_s", "command", "run_dir", "recipe_file"}


def _strip(obj: object) -> object:
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in VOLATILE}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def hashes(run_dir: Path) -> dict[str, str]:
    """sha256 of the deterministic content of one run directory."""
    out = {
        "frames.csv": _sha((run_dir / "frames.csv").read_bytes()),
        "events.csv": _sha((run_dir / "events.csv").read_bytes()),
    }
    meta = yaml.safe_load((run_dir / "run.yaml").read_text(encoding="utf-8"))
    out["run.yaml"] = _sha(json.dumps(_strip(meta), sort_keys=True, default=str).encode())
    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    out["summary.json"] = _sha(json.dumps(_strip(summary), sort_keys=True).encode())
    return out


def run_one(name: str, base: Path) -> dict[str, object]:
    out = base / name
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    if name == "synth":
        cmd = [sys.executable, "-c", SYNTH, str(out)]
    else:
        mode, recipe, duration_s, seed = RUNS[name]
        cmd = [sys.executable, "-m", "smarig", "run", mode, "--port", f"sim://?seed={seed}",
               "--recipe", str(ROOT / recipe), "--out", str(out), "--duration", f"{duration_s:g}",
               "--quiet"]  # fmt: skip
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    wall = time.monotonic() - t0
    if not (out / "frames.csv").exists():
        raise SystemExit(f"{name}: no frames.csv (exit {proc.returncode}):\n{proc.stderr}")
    rows = (out / "frames.csv").read_bytes().count(b"\n") - 1
    return {"run": name, "exit": proc.returncode, "rows": rows, "wall_s": round(wall, 1),
            **hashes(out)}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--out", help="keep the run directories here (default: a temporary one)")
    ap.add_argument("--only", default=",".join([*RUNS, "synth"]), help="comma-separated subset of runs")
    ap.add_argument("--json", help="write the hashes to this file")
    ap.add_argument("--compare", help="compare with the hashes in this file (exit 1 on a difference)")
    args = ap.parse_args(argv)
    names = [n for n in args.only.split(",") if n]
    for n in names:
        if n not in RUNS and n != "synth":
            ap.error(f"--only: unknown run {n!r}, expected some of {', '.join(RUNS)}, synth")
    with tempfile.TemporaryDirectory(prefix="smarig-identity-") as tmp:
        base = Path(args.out) if args.out else Path(tmp)
        results = [run_one(n, base) for n in names]
    for r in results:
        print(f"{r['run']}: exit {r['exit']}, {r['rows']} rows, {r['wall_s']} s")
        for f in ("frames.csv", "events.csv", "run.yaml", "summary.json"):
            print(f"  {r[f]}  {f}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    if args.compare:
        before = {r["run"]: r for r in json.loads(Path(args.compare).read_text(encoding="utf-8"))}
        bad = []
        for r in results:
            b = before.get(str(r["run"]))
            if b is None:
                continue
            for f in ("frames.csv", "events.csv", "run.yaml", "summary.json"):
                if b[f] != r[f]:
                    bad.append(f"{r['run']}/{f}")
        print("identical" if not bad else "DIFFERENT: " + ", ".join(bad))
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
