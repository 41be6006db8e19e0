"""The sweep coordinator: expand, skip what is done, dispatch batches, stream results to disk.

The coordinator holds the point list and the ids done, never a run: workers
return compact records (:func:`smarig.sweep.point.execute_point`), which are
written to ``records/`` and appended to the tables as they come.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smarig import __version__
from smarig.parallel import Backend
from smarig.sweep.point import BASELINE_DURATION_S, PointTask, run_batch
from smarig.sweep.spec import Key, SweepError, SweepSpec
from smarig.sweep.store import (
    SweepDir,
    TableWriter,
    floor_columns,
    floor_rows,
    key_types,
    table_columns,
    table_rows,
)

log = logging.getLogger(__name__)

#: A batch should keep a worker busy about this long (s): tasks of seconds, not milliseconds.
BATCH_TARGET_S = 5.0
#: Simulated seconds per wall second assumed when sizing batches (sim:// on one core).
ASSUMED_SPEED = 300.0


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`."""

    root: Path
    n_points: int
    n_done: int
    n_run: int
    n_failed: int
    interrupted: bool
    wall_s: float
    backend: str


def sweep_meta(recipe_path: Path, loaded: Any, spec: SweepSpec, path: str,
               baseline: bool) -> dict[str, Any]:
    """sweep.json: what defines this sweep (compared on resume) and where it came from."""
    ident = {
        "recipe": str(recipe_path.resolve()),
        "recipe_data": loaded.data,
        "mode": loaded.mode,
        "spec": spec.describe(),
        "keys": [{"name": k.name, "kind": k.kind, "wire": k.wire, "field": k.field}
                 for k in spec.keys],
        "path": path,
        "baseline": baseline,
    }
    digest = hashlib.sha256(json.dumps(ident, sort_keys=True, default=str).encode()).hexdigest()
    return {**ident, "identity": digest, "smarig_version": __version__}


def estimate_point_s(loaded: Any, baseline: bool) -> float:
    """Wall seconds one point may take (for batch sizing): its simulated time / ASSUMED_SPEED."""
    sim_s = float(loaded.recipe.duration_s)
    if baseline and loaded.mode == "prfc":
        sim_s += BASELINE_DURATION_S * len(loaded.recipe.wire_names())
    elif baseline and loaded.mode == "prdfc":
        sim_s *= 2
    return sim_s / ASSUMED_SPEED


def batch_size(n_todo: int, workers: int, point_s: float, target_s: float = BATCH_TARGET_S) -> int:
    """Points per task: enough for ``target_s`` of work, but at least 4 tasks per worker."""
    by_time = max(1, math.ceil(target_s / max(point_s, 1e-6)))
    by_balance = max(1, n_todo // max(1, 4 * workers))
    return max(1, min(by_time, by_balance))


def _batches(tasks: Sequence[PointTask], size: int) -> Iterator[list[PointTask]]:
    for i in range(0, len(tasks), size):
        yield list(tasks[i : i + size])


def run_sweep(
    root: str | Path,
    recipe_path: str | Path,
    mode: str,
    spec: SweepSpec,
    backend: Backend,
    *,
    path: str = "port",
    baseline: bool = True,
    keep_runs: bool = False,
    table_format: str = "parquet",
    batch: int | None = None,
    on_record: Callable[[dict[str, Any], int, int], None] | None = None,
    executor: Callable[[Sequence[PointTask]], list[dict[str, Any]]] = run_batch,
) -> SweepResult:
    """Run (or resume) the sweep in ``root``; returns when every point is done or on Ctrl-C.

    Parameters
    ----------
    root : path
        Sweep directory (created; an existing one of the same sweep is resumed).
    recipe_path, mode
        The recipe and its mode, as ``smarig run MODE --recipe FILE``.
    spec : SweepSpec
    backend : Backend
        Where batches run (:func:`smarig.parallel.open_backend`).
    path : str
        Simulation path of every point (``port``: sim:// through the runner).
    baseline : bool
        Run PRFC's binary / PRDFC's displacement-PI baselines and judge the floors.
    keep_runs : bool
        Keep every run directory under ``runs/``.
    table_format : str
        ``parquet`` or ``csv``.
    batch : int or None
        Points per task (default: :func:`batch_size`).
    on_record : callable or None
        ``on_record(record, n_done, n_points)`` after each record is kept (progress).
    executor : callable
        What a backend task runs on a batch (tests inject cheap ones).

    Raises
    ------
    SweepError
        ``root`` holds another sweep or something else.
    """
    from smarig.recipe import load_recipe

    t0 = time.monotonic()
    recipe_path = Path(recipe_path)
    loaded = load_recipe(recipe_path, mode=mode)
    sd = SweepDir(root)
    meta = sweep_meta(recipe_path, loaded, spec, path, baseline)
    if sd.exists():
        old = sd.meta()
        if old.get("identity") != meta["identity"]:
            raise SweepError(
                f"{sd.root}: holds another sweep (recipe, mode, keys, values, seeds or path "
                "differ, or the recipe file changed): resume with the same command, or choose "
                "another --out"
            )
    else:
        sd.create(meta, spec.points())
    names = [k.name for k in spec.keys]
    types = key_types(meta["spec"])
    done = sd.done()
    n_points = spec.n_points
    keys: tuple[Key, ...] = tuple(spec.keys)
    todo = [
        PointTask(int(p["point"]), {n: p[n] for n in names}, keys, str(recipe_path),
                  loaded.data, mode, path, baseline,
                  str(sd.root / "runs" / f"{int(p['point']):06d}") if keep_runs else None)
        for p in sd.points() if int(p["point"]) not in done
    ]
    floors = baseline and mode in ("prfc", "prdfc")
    table = TableWriter(sd.table_path("table", table_format), table_columns(names), types)
    rob = (TableWriter(sd.table_path("robustness", table_format), floor_columns(names), types)
           if floors else None)
    n_done, n_failed, n_run, interrupted = 0, 0, 0, False
    try:
        for rec in sd.iter_records():  # a resumed sweep: what is already done, first
            table.write(table_rows(rec, names, types))
            if rob is not None:
                rob.write(floor_rows(rec, names, types))
            n_done += 1
            n_failed += rec.get("status") != "success"
        size = batch or batch_size(len(todo), backend.workers, estimate_point_s(loaded, baseline))
        log.info("sweep %s: %d of %d points to run, %d per task, on %s", sd.root, len(todo),
                 n_points, size, backend.describe())
        for records in backend.map_unordered(executor, _batches(todo, size)):
            for rec in records:
                if rec.get("status") == "aborted":
                    interrupted = True
                    continue  # not kept: it runs again on resume
                sd.write_record(rec)
                table.write(table_rows(rec, names, types))
                if rob is not None:
                    rob.write(floor_rows(rec, names, types))
                n_done += 1
                n_run += 1
                n_failed += rec.get("status") != "success"
                if on_record is not None:
                    on_record(rec, n_done, n_points)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        table.close()
        if rob is not None:
            rob.close()
    return SweepResult(sd.root, n_points, n_done, n_run, n_failed, interrupted,
                       time.monotonic() - t0, backend.describe())


def check_points(recipe_path: str | Path, mode: str, spec: SweepSpec, limit: int = 200) -> None:
    """Refuse, before any run, a value the recipe, the plant or the URL grammar would refuse.

    Every ``--grid`` value of every key is checked (the other keys at their first
    value), and up to ``limit`` of the ``--vary`` draws.

    Raises
    ------
    SweepError
        Naming the key, the value and what refused it.
    """
    from smarig.errors import SmarigError
    from smarig.recipe import load_recipe
    from smarig.sweep.point import point_setup

    recipe_path = Path(recipe_path)
    loaded = load_recipe(recipe_path, mode=mode)
    first = next(spec.points())
    keys = tuple(spec.keys)
    trials: list[tuple[str, dict[str, Any]]] = [("", first)]
    for k, vals in spec.grid:
        trials += [(k.name, {**first, k.name: v}) for v in vals[1:]]
    for i, p in enumerate(spec.points()):
        if not spec.vary or i >= limit:
            break
        trials.append(("--vary", p))
    for name, values in trials:
        task = PointTask(-1, values, keys, str(recipe_path), loaded.data, mode)
        try:
            point_setup(task)
        except SmarigError as exc:
            what = f"{name}={values[name]!r}" if name and name != "--vary" else json.dumps(values)
            raise SweepError(f"sweep point {what}: {exc}") from None
