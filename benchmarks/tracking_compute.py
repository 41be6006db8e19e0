"""Per-sample compute of the tracking controller (observer + feedforward + PI).

    .venv/bin/python benchmarks/tracking_compute.py [--recipe configs/tracking.yaml] [--set K=V]

Runs the recipe once on sim:// (recorded in a temporary directory), then feeds the
recorded frames to a fresh controller built from the same recipe and times each
``update`` (time.perf_counter_ns): p50, p99 and max per sample, and the margin of the
p99 against the 50 ms sample period of a 20 Hz bench; then the same in the thread's
CPU time (time.thread_time_ns), which leaves out the scheduler's time slices given
to other processes on a loaded machine. The floor (docs/tracking.md): p99 under
2 ms on this machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from smarig.control.base import Sample
from smarig.recipe import load_recipe
from smarig.record import read_run
from smarig.runner.loop import Runner
from smarig.runner.modes import build_controller

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recipe", default=str(ROOT / "configs" / "tracking.yaml"))
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--port", default="sim://?seed=0")
    args = ap.parse_args()
    loaded = load_recipe(args.recipe, overrides=args.overrides)
    with tempfile.TemporaryDirectory() as tmp:
        res = Runner(loaded, args.port, Path(tmp) / "run", command_line=["bench"]).run()
        run = read_run(res.run_dir)
    names = loaded.recipe.wire_names()
    c = run.columns
    ctl = build_controller(loaded)
    n = len(run.t)
    times = np.empty(n)
    cpu = np.empty(n)
    for i in range(n):
        s = Sample(float(c["t_s"][i]), tuple(float(c[f"{w}_r_ohm"][i]) for w in names),
                   tuple(float(c[f"{w}_r_raw_ohm"][i]) for w in names), float(c["disp_mm"][i]),
                   float(c["force_n"][i]), tuple(int(c[f"{w}_duty"][i]) for w in names))
        c0 = time.thread_time_ns()
        t0 = time.perf_counter_ns()
        ctl.update(s)
        times[i] = (time.perf_counter_ns() - t0) * 1e-6
        cpu[i] = (time.thread_time_ns() - c0) * 1e-6
    p50, p99, mx = np.percentile(times, 50), np.percentile(times, 99), times.max()
    period = 1e3 / loaded.recipe.rig.sample_rate_hz
    print(f"{n} samples of {args.recipe}: per sample p50 {p50:.3f} ms, p99 {p99:.3f} ms, "
          f"max {mx:.3f} ms; p99 margin to the {period:.0f} ms period {period / p99:.0f}x; "
          f"floor p99 < 2 ms: {'met' if p99 < 2.0 else 'NOT met'}")
    # the same samples in this thread's CPU time: the compute itself, without the time
    # the scheduler gave other processes (a shared machine's load shows in the wall p99)
    print(f"  thread CPU time per sample: p50 {np.percentile(cpu, 50):.3f} ms, p99 "
          f"{np.percentile(cpu, 99):.3f} ms, max {cpu.max():.3f} ms; load average "
          f"{os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
