"""Sweep and fit scaling on this machine, each ratio measured within one run.

    PYTHONPATH=src python3 benchmarks/sweep_bench.py [--only scaling,dask,fit,memory,fastpath]
        [--prfc] [--points 64] [--memory-points 10000] [--fit-starts 8] [--json]

- ``scaling``: one 64-point sweep (binary, heating time x ambient x seeds, 150 s runs,
  via sim://; ``--prfc``: configs/prfc.yaml at full length with its baselines, 4 x 4 x 4
  heating time x ambient x seeds) run in this process (1 worker) and on a joblib pool
  of 2 processes, in the order 1, 2, 2, 1, each into a fresh directory (the pool's
  start included); the wall times and the ratio of their sums.
- ``dask``: the per-task overhead of the Dask backend (LocalCluster, 2 workers):
  the round trip of empty tasks, and, on real points, the share of the workers'
  time not spent in points (1 - sum of the points' own wall times / (wall x workers)).
- ``fit``: ``smarig.fit.fit`` of sma1's default free set (14 parameters) on two
  synthetic runs (a 150 s binary pulse and a 143 s train of minor loops, 5862
  frames) from eight starts (``--fit-starts``), serially and with the starts on a
  joblib pool of 2 (what the fit runs in this process then on two threads, as
  ``smarig fit --jobs 2`` does), in the order serial, pool, pool, serial (the results must be
  identical; the ratio of the sums of wall times). The pool is started first and timed apart (``pool_start_s``:
  process start, imports and the kernel's cache, paid once per ``smarig fit --jobs``
  command).
- ``identity-full`` (not in the default set: about 15 min on a loaded 2-core machine):
  the 3 x 3 x 4 PRFC sweep of tests/sweep/test_sweep_sim.py at full length (five
  cycles) with ``--jobs 2`` and ``--dask local``; wall times and whether the tables
  are identical.
- ``fastpath``: one 500 s PRFC run (configs/prfc.yaml, seed 1) through ``sim://`` and
  the runner, through the in-process fast path writing its run directory, and through
  the fast path keeping the record in memory (what a sweep does when it keeps no runs),
  twice each after one warm-up run of each, interleaved; the wall times and the ratios
  of their sums.
- ``memory``: the coordinator's peak resident memory over a 10 000-point sweep
  whose points are made-up records of the real form (no simulation: the
  coordinator's own cost), on a joblib pool of 2.

Prints the load average before and after: the machine is shared, and other jobs on
its two cores slow the parallel runs more than the serial one.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from smarig.parallel import Backend, open_backend  # noqa: E402
from smarig.sweep import build_spec, run_sweep  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _sweep(recipe: Path, mode: str, grid: list[str], seeds: str, be: Backend, out: Path,
           **kw) -> tuple[float, object]:
    from smarig.recipe import load_recipe

    spec = build_spec(grid, [], load_recipe(recipe).recipe.wire_names(), seeds=seeds)
    t0 = time.perf_counter()
    res = run_sweep(out, recipe, mode, spec, be, **kw)
    return time.perf_counter() - t0, res


def scaling(prfc: bool, tmp: Path) -> dict:
    if prfc:
        recipe, mode = ROOT / "configs" / "prfc.yaml", "prfc"
        grid = ["controller.heating.heat_s_per_wire.sma1=4:5.5:0.5", "ambient=20:26:2"]
    else:
        recipe, mode = ROOT / "configs" / "binary.yaml", "binary"
        grid = ["controller.heat_s=4:7:1", "ambient=20:26:2", "duration_s=150"]
    out: dict = {"recipe": str(recipe.relative_to(ROOT)), "points": 64, "load_before": _load()}
    # A B B A: 1 worker, 2 workers, 2 workers, 1 worker, each into a fresh directory, so a
    # load that changes steadily over the run weighs on both alike
    walls: dict[str, list[float]] = {"1": [], "2": []}
    for i, jobs in enumerate((1, 2, 2, 1)):
        with open_backend(jobs=jobs) as be:
            wall, res = _sweep(recipe, mode, grid, "1:4", be, tmp / f"s{i}_{jobs}")
        assert res.n_done == 64  # type: ignore[attr-defined]
        walls[str(jobs)].append(round(wall, 2))
    out["walls_1_worker_s"], out["walls_2_workers_s"] = walls["1"], walls["2"]
    out["speedup"] = round(sum(walls["1"]) / sum(walls["2"]), 3)
    out["load_after"] = _load()
    return out


def identity_full(tmp: Path) -> dict:
    """The CI case at full length: 3 x 3 x 4 PRFC (SMA1's heating time x ambient x seeds,
    configs/prfc.yaml as shipped, baselines) on joblib 2 and on a Dask LocalCluster of 2;
    wall times and whether the tables are identical."""
    from smarig.sweep import read_table

    recipe = ROOT / "configs" / "prfc.yaml"
    grid = ["controller.heating.heat_s_per_wire.sma1=4:6:1", "ambient=20:24:2"]
    out: dict = {"points": 36, "load_before": _load()}
    for name, kw in (("jobs_2", {"jobs": 2}), ("dask_local", {"dask": "local"})):
        with open_backend(**kw) as be:
            out[f"{name}_s"], _ = _sweep(recipe, "prfc", grid, "1:4", be, tmp / name)
    same = True
    for table in ("table.parquet", "robustness.parquet"):
        a, b = (read_table(tmp / n / table) for n in ("jobs_2", "dask_local"))
        key = [c for c in a]
        ra = sorted(zip(*(a[c] for c in key), strict=True), key=repr)
        rb = sorted(zip(*(b[c] for c in key), strict=True), key=repr)
        same = same and list(a) == list(b) and ra == rb
    out["identical_tables"] = same
    out["load_after"] = _load()
    return out


def _noop(batch):
    return []


def dask_overhead(tmp: Path) -> dict:
    out: dict = {"load_before": _load()}
    with open_backend(dask="local") as be:
        n = 200
        list(be.map_unordered(_noop, [[] for _ in range(20)]))  # warm the workers
        t0 = time.perf_counter()
        list(be.map_unordered(_noop, [[] for _ in range(n)]))
        out["empty_task_round_trip_ms"] = round(1e3 * (time.perf_counter() - t0) / n, 3)
        recipe = ROOT / "configs" / "binary.yaml"
        wall, _ = _sweep(recipe, "binary", ["controller.heat_s=4:5:1", "ambient=20:26:2",
                                            "duration_s=150"], "1:2", be, tmp / "dask")
        import json as _j

        busy = sum(_j.loads(p.read_text())["wall_s"] for p in (tmp / "dask" / "records").glob(
            "*.json"))
        out["points"] = 16
        out["wall_s"] = round(wall, 3)
        out["points_time_s"] = round(busy, 3)
        out["idle_share_pct"] = round(100 * (1 - busy / (wall * be.workers)), 2)
        # with tasks of BATCH_TARGET_S (5 s), the round trip as a share of a task:
        out["round_trip_share_of_5s_task_pct"] = round(
            100 * out["empty_task_round_trip_ms"] * 1e-3 * be.workers / 5.0, 4)
    out["load_after"] = _load()
    return out


def _fit_runs(tmp: Path):
    """Two synthetic runs of sma1 a user would fit it on: a 150 s binary pulse (5 V, 5 s)
    and minor loops (triangles to 3, 4 and 5 V at 0.5 V/s, 30 s apart), noise seeds 1, 2."""
    from smarig.fit import load_run
    from smarig.fit.synth import binary_duty, synth_run, triangles_duration_s, triangles_duty
    from smarig.plant import preset, rig_preset

    truth = preset("sma1")
    synth_run(tmp / "fit_binary", truth, rig_preset("sma1"), binary_duty(5.0, 5.0), 150.0,
              seed=1, preset_name="sma1", mode="binary")
    peaks = [3.0, 4.0, 5.0]
    synth_run(tmp / "fit_loops", truth, rig_preset("sma1"), triangles_duty(peaks, 0.5, rest_s=30.0),
              triangles_duration_s(peaks, 0.5, rest_s=30.0), seed=2, preset_name="sma1",
              mode="profile")
    base = replace(truth, h0_w_m2k=truth.h0_w_m2k * 0.92, as_c=truth.as_c + 1.5,
                   af_c=truth.af_c - 1.5, stroke_m=truth.stroke_m * 0.95,
                   r_m_ohm=truth.r_m_ohm + 0.004)
    return [load_run(tmp / "fit_binary"), load_run(tmp / "fit_loops")], base


def fit_scaling(tmp: Path, starts: int = 8) -> dict:
    """``smarig fit`` of sma1's default free set (14 parameters) on two runs (:func:`_fit_runs`)
    from ``starts`` starts, serially and with the starts on a joblib pool of 2, in the order
    serial, pool, pool, serial; the results must be identical."""
    from smarig.fit import fit

    runs, base = _fit_runs(tmp)
    out: dict = {"starts": starts, "frames": [d.n for d in runs], "load_before": _load()}
    fit(runs, base, n_starts=1, workers=1)  # warm-up: imports, the kernel's cache
    walls: dict[str, list[float]] = {"serial": [], "jobs_2": []}
    results = []
    with open_backend(jobs=2) as be:
        t0 = time.perf_counter()
        # start the pool; each worker imports the fit and loads the replay kernel
        list(be.map_unordered(_warm_fit, [runs[:1], runs[:1]]))
        out["pool_start_s"] = round(time.perf_counter() - t0, 3)
        for how in ("serial", "jobs_2", "jobs_2", "serial"):
            t0 = time.perf_counter()
            if how == "serial":
                res = fit(runs, base, n_starts=starts, workers=1)
            else:
                res = fit(runs, base, n_starts=starts, backend=be)
            walls[how].append(round(time.perf_counter() - t0, 3))
            results.append(res)
    out["serial_s"], out["jobs_2_s"] = walls["serial"], walls["jobs_2"]
    first = results[0]
    out["identical"] = all(
        r.wire == first.wire and r.cost == first.cost and r.start_costs == first.start_costs
        and r.nfev == first.nfev and r.warnings == first.warnings for r in results)
    out["nfev"] = first.nfev
    out["speedup"] = round(sum(walls["serial"]) / sum(walls["jobs_2"]), 3)
    out["load_after"] = _load()
    return out


def _warm_fit(runs):
    from smarig.fit.replay import replay
    from smarig.plant import preset

    replay(preset("sma1"), runs[0])
    return []


def _fake_batch(tasks):
    out = []
    for t in tasks:
        cycles = [{"wire": w, "heat_on_s": 40.0 * k, "heat_off_s": 40.0 * k + 4.0,
                   "release_s": 40.0 * k + 20.0, "T_ab_s": 1.8, "T_bc_s": 2.2, "T_cd_s": 2.9,
                   "T_df_s": 36.0, "cycle_s": 42.0 + 0.01 * t.point, "max_disp_mm": 0.84,
                   "ms_disp_mm": 0.75, "ms_s": 60.0, "mf_s": 96.0, "offset_mm": 0.01,
                   "b_s": 1.8, "energy_j": 20.0} for w in ("sma1", "sma2") for k in range(5)]
        out.append({"point": t.point, "values": dict(t.values), "path": "port", "mode": "prfc",
                    "status": "success", "reason": "controller finished (done)",
                    "frames": 10000, "duration_s": 520.0,
                    "analyze": {"run": "", "mode": "prfc", "status": "success", "cycles": cycles,
                                "skipped": [], "tracking": {}},
                    "floors": [{"wire": w, "meets": True, "why": "", "gain_pct": 22.0}
                               for w in ("sma1", "sma2")]})
    return out


def memory(n: int, tmp: Path) -> dict:
    recipe = ROOT / "configs" / "prfc.yaml"
    spec = build_spec(["ambient=18:30:0.5"], ["sma1.af_c=normal(80,1.5)"], ("sma1", "sma2"),
                      samples=max(1, n // 25 // 4), seeds="1:4")
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with open_backend(jobs=2) as be:
        res = run_sweep(tmp / "mem", recipe, "prfc", spec, be, executor=_fake_batch, batch=100)
    return {"points": res.n_done, "wall_s": round(time.perf_counter() - t0, 2),
            "coordinator_peak_rss_mb": round(
                resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "rss_before_mb": round(rss0 / 1024, 1)}


def fastpath(tmp: Path) -> dict:
    from smarig.recipe import load_recipe
    from smarig.sweep.fast import simulate_fast
    from smarig.sweep.point import SIM_PATHS, SimSettings

    loaded = load_recipe(ROOT / "configs" / "prfc.yaml", mode="prfc",
                         overrides=["duration_s=500"])
    st = SimSettings(port={"seed": 1},
                     wires=tuple((w.name, w.preset or w.name, {}) for w in loaded.recipe.rig.wires))
    paths = {
        "port": SIM_PATHS["port"],
        "fast": SIM_PATHS["fast"],
        "memory": lambda ld, s, d: simulate_fast(ld, s, d, record=False),
    }
    walls: dict[str, list[float]] = {k: [] for k in paths}
    order = ("port", "fast", "memory", "memory", "fast", "port", "port", "fast", "memory")
    for k, name in enumerate(order):
        t0 = time.perf_counter()
        paths[name](loaded, st, tmp / f"fp{k}")
        if k >= 3:  # the first of each is the warm-up
            walls[name].append(time.perf_counter() - t0)
    return {"port_s": [round(x, 2) for x in walls["port"]],
            "fast_s": [round(x, 2) for x in walls["fast"]],
            "memory_s": [round(x, 2) for x in walls["memory"]],
            "speedup_fast": round(sum(walls["port"]) / sum(walls["fast"]), 2),
            "speedup_memory": round(sum(walls["port"]) / sum(walls["memory"]), 2),
            "load_avg": os.getloadavg()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default="scaling,dask,fit,memory,fastpath")
    ap.add_argument("--prfc", action="store_true", help="scaling on full PRFC points")
    ap.add_argument("--memory-points", type=int, default=10000)
    ap.add_argument("--fit-starts", type=int, default=8, help="starts of the fit benchmark")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    parts = args.only.split(",")
    results: dict = {}
    with tempfile.TemporaryDirectory(prefix="smarig-sweep-bench-") as d:
        tmp = Path(d)
        if "memory" in parts:  # first: the peak RSS is the process's over its life
            results["memory"] = memory(args.memory_points, tmp)
        if "scaling" in parts:
            results["scaling"] = scaling(args.prfc, tmp)
        if "dask" in parts:
            results["dask"] = dask_overhead(tmp)
        if "fit" in parts:
            results["fit"] = fit_scaling(tmp, args.fit_starts)
        if "fastpath" in parts:
            results["fastpath"] = fastpath(tmp)
        if "identity-full" in parts:
            results["identity_full"] = identity_full(tmp)
    print(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
