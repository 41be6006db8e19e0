"""The loop's frame processing with and without the live views, as ratios.

Runs the same two-wire binary experiment on ``sim://`` in virtual time (the
worst case for an observer: thousands of frames per wall second instead of 20)
with each observer configuration, interleaved ``--repeats`` times, and reports
per configuration the median over repeats of

- ``p50_us``, ``p99_us``: host processing per frame (``Runner(timing=True)``:
  signals, controller, command, CSV row, and the observer's ``on_frame``);
- ``mean_us``: mean host processing per frame (robust where p99 is not);
- ``cpu_us_per_frame``: CPU time of the loop's own thread per frame
  (``time.thread_time``: emulated firmware and parsing included; the drawing
  process and rich's refresh thread are not counted, being elsewhere). It
  does not move when other programs load the machine, so it is the fairest
  measure of what an observer adds to the loop;
- ``wall_us_per_frame``: the whole loop's wall time per frame, which also feels
  a drawing process or a rich refresh thread competing for the CPU and the GIL
  (and every other program on the machine);

and each one's ratio to the run without any observer (``--quiet``). The budget
is ``smarig bench``'s: host processing p99 under 1 ms per frame.

Usage::

    PYTHONPATH=src python benchmarks/liveplot_bench.py [--duration 600] [--repeats 3] [--json]
    PYTHONPATH=src python benchmarks/liveplot_bench.py --realtime --duration 20 --repeats 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

BUDGET_P99_US = 1000.0
_KEYS = ("p50_us", "p99_us", "mean_us", "cpu_us_per_frame", "wall_us_per_frame")


def _recipe(duration_s: float) -> Any:
    from smarig.recipe import load_recipe

    data = {
        "mode": "binary",
        "duration_s": duration_s,
        "rig": {"wires": [{"name": "w1", "preset": "sma1"}, {"name": "w2", "preset": "sma2"}]},
        "controller": {"heat_start_s": 5, "heat_s": 3, "period_s": 60,  # within both heat budgets
                       "cycles": max(1, int(duration_s // 60))},
    }
    return load_recipe(None, data=data)


def _observer(name: str, tmp: Path) -> tuple[Any, list[Any]]:
    """The observer for configuration ``name`` and the things to clean up."""
    from rich.console import Console

    from smarig.cli.ui.liveplot import LivePlot
    from smarig.cli.ui.status import Fanout, PlainStatus, RichStatus

    devnull = open(os.devnull, "w")  # noqa: SIM115 - closed by the caller
    keep: list[Any] = [devnull]
    if name == "none":
        return None, keep
    if name == "plain":
        return PlainStatus(stream=devnull), keep
    rich = RichStatus(console=Console(file=devnull, force_terminal=True, width=110))
    if name == "rich":
        return rich, keep
    plot = LivePlot(png=tmp / "live.png")
    if name == "plot":
        return plot, keep
    if name == "rich+plot":
        return Fanout(rich, plot), keep
    raise ValueError(name)


def one_run(name: str, duration_s: float, realtime: bool = False) -> dict[str, float]:
    from smarig.runner import Runner

    loaded = _recipe(duration_s)
    url = "sim://?wires=sma1,sma2&seed=1" + ("&realtime=1" if realtime else "")
    with tempfile.TemporaryDirectory() as tmp:
        observer, keep = _observer(name, Path(tmp))
        runner = Runner(loaded, url, Path(tmp) / "run",
                        observer=observer, timing=True, command_line=["liveplot_bench"])
        t0, c0 = time.perf_counter(), time.thread_time()
        res = runner.run()
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
        for f in keep:
            f.close()
    if res.status != "success":
        raise RuntimeError(f"{name}: bench run did not succeed: {res.reason}")
    ft = np.asarray(runner.frame_times)
    frames = res.summary["frames"]
    return {"p50_us": float(np.percentile(ft, 50) * 1e6),
            "p99_us": float(np.percentile(ft, 99) * 1e6),
            "mean_us": float(ft.mean() * 1e6),
            "cpu_us_per_frame": cpu / frames * 1e6,
            "wall_us_per_frame": wall / frames * 1e6, "frames": frames}


def bench(duration_s: float, repeats: int,
          configs: tuple[str, ...] = ("none", "plain", "rich", "plot", "rich+plot"),
          realtime: bool = False) -> dict[str, Any]:
    runs: dict[str, list[dict[str, float]]] = {c: [] for c in configs}
    for _ in range(repeats):
        for c in configs:  # interleaved, so machine load drifts hit every configuration
            runs[c].append(one_run(c, duration_s, realtime))
    out: dict[str, Any] = {"duration_s": duration_s, "repeats": repeats, "realtime": realtime,
                           "budget_p99_us": BUDGET_P99_US, "configs": {}}
    for c, rs in runs.items():
        out["configs"][c] = {k: statistics.median(r[k] for r in rs) for k in (*_KEYS, "frames")}
    base = out["configs"]["none"]
    for m in out["configs"].values():
        for k in _KEYS:
            m[f"{k}_ratio"] = m[k] / base[k]
        m["within_budget"] = m["p99_us"] < BUDGET_P99_US
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=600.0, help="device seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--configs", default="none,plain,rich,plot,rich+plot",
                    help="comma separated, 'none' first (the baseline)")
    ap.add_argument("--realtime", action="store_true",
                    help="pace sim:// to the wall clock (frames at 20 Hz, as on the bench) "
                         "instead of virtual time; use a short --duration")
    a = ap.parse_args(argv)
    res = bench(a.duration, a.repeats, tuple(a.configs.split(",")), a.realtime)
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    frames = int(res["configs"]["none"]["frames"])
    clock = "real time" if a.realtime else "virtual time"
    print(f"two-wire binary on sim:// ({clock}), {a.duration:g} s device time ({frames} frames), "
          f"median of {a.repeats}; budget: p99 < {BUDGET_P99_US:g} us per frame")
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    head = "".join(f"{k.replace('_us', ' us').replace('_per_frame', '/frame'):>18}{'x':>6}"
                   for k in _KEYS)
    print(f"{'config':<10}{head}  p99 budget")
    for c, m in res["configs"].items():
        cells = "".join(f"{m[k]:18.1f}{m[k + '_ratio']:6.2f}" for k in _KEYS)
        print(f"{c:<10}{cells}  {'ok' if m['within_budget'] else 'OVER'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
