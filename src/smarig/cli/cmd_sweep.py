"""``smarig sweep RECIPE --mode MODE --grid KEY=VALUES ... [--vary KEY=DIST --samples N]
[--seeds VALUES] [--jobs N | --dask ADDRESS] [--out DIR]``: many simulated runs, one table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a recipe over a grid or a Monte Carlo of settings on sim:// (docs/sweeps.md)",
        description="Run RECIPE on simulated rigs at every point of a grid (--grid), a Monte "
        "Carlo (--vary, --samples) and noise seeds (--seeds); analyse every run as smarig "
        "analyze does; for prfc and prdfc judge the floors against their baselines. Writes a "
        "sweep directory (points, records, table.parquet, robustness.parquet, plots, "
        "summary.html); running the same command again resumes it.",
    )
    p.add_argument("recipe", help="YAML recipe")
    p.add_argument("--mode", help="controller to run (default: the recipe's mode)")
    p.add_argument("--out", help="sweep directory (default: sweeps/<UTC timestamp>-<MODE>/); "
                   "an existing one of the same sweep is resumed")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=VALUES",
                   help="swept key: a recipe key (as --set), a sim:// parameter (ambient, ...) or "
                        "a wire parameter (sma1.af_c); VALUES a list 4,5,6 or start:stop:step "
                        "(stop included); repeatable")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=DIST",
                   help="Monte Carlo key: normal(mu,sigma) or uniform(a,b); repeatable")
    p.add_argument("--samples", type=int, help="Monte Carlo draws (with --vary)")
    p.add_argument("--sample-seed", type=int, default=0,
                   help="seed of the Monte Carlo draws (default 0)")
    p.add_argument("--seeds", metavar="VALUES",
                   help="sim:// noise seeds, as VALUES of --grid (default: 0)")
    p.add_argument("--jobs", type=int, help="processes of the local pool (default: the core "
                   "count; 1: this process)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run on dask.distributed: tcp://SCHEDULER:8786, or 'local' for a "
                        "LocalCluster of 2 workers")
    p.add_argument("--batch", type=int, help="points per task (default: tasks of about 5 s)")
    p.add_argument("--via-port", action="store_true",
                   help="run every point through sim:// and the runner, as smarig run does "
                        "(default: the in-process fast path, the same frames without the "
                        "serial line)")
    p.add_argument("--keep-runs", action="store_true",
                   help="keep every run directory under SWEEP/runs/ (default: records only)")
    p.add_argument("--no-baseline", action="store_true",
                   help="prfc/prdfc: skip the baselines and the floors")
    p.add_argument("--table-format", choices=("parquet", "csv"),
                   help="table files (default: parquet, csv where pyarrow is missing)")
    p.add_argument("--no-plots", action="store_true", help="skip the plots and summary.html")
    p.add_argument("--quiet", action="store_true", help="no line per finished point")
    p.set_defaults(func=sweep)


def _default_out(mode: str) -> Path:
    from smarig.record.writer import utc_now

    return Path("sweeps") / f"{utc_now().strftime('%Y%m%dT%H%M%SZ')}-{mode}"


def sweep(args: argparse.Namespace) -> int:
    from smarig.cli import EXIT_ABORTED, EXIT_OK
    from smarig.errors import RecipeError
    from smarig.parallel import open_backend
    from smarig.recipe import load_recipe
    from smarig.sweep import SweepError, build_spec, check_points, run_sweep
    from smarig.sweep.store import have_pyarrow

    recipe = Path(args.recipe)
    loaded = load_recipe(recipe, mode=args.mode)
    mode = loaded.mode
    try:
        spec = build_spec(args.grid, args.vary, loaded.recipe.wire_names(), args.samples,
                          args.seeds, args.sample_seed)
        check_points(recipe, mode, spec)
    except SweepError as exc:
        raise RecipeError(str(exc)) from None
    if args.jobs is not None and args.jobs < 1:
        raise RecipeError(f"--jobs: expected at least 1 process, got {args.jobs}")
    from smarig.parallel import BackendError, check_dask_address

    try:
        check_dask_address(args.dask)
    except BackendError as exc:
        raise RecipeError(str(exc)) from None
    if args.batch is not None and args.batch < 1:
        raise RecipeError(f"--batch: expected at least 1 point per task, got {args.batch}")
    fmt = args.table_format or ("parquet" if have_pyarrow() else "csv")
    if fmt == "parquet" and not have_pyarrow():
        raise RecipeError("--table-format parquet: pyarrow is not installed; use csv")
    out = Path(args.out) if args.out else _default_out(mode)
    how = "through the runner" if args.via_port else "in process, the fast path"
    print(f"sweep {out}: {spec.n_points} points of {mode} on sim:// ({how})")

    def progress(rec: dict, n: int, total: int) -> None:
        if args.quiet:
            return
        vals = ", ".join(f"{k}={v}" for k, v in rec["values"].items())
        why = ""
        for f in rec.get("floors") or []:
            if not f.get("meets"):
                why += f" {f.get('wire') or 'run'}: {f.get('why')}"
        print(f"[{n}/{total}] point {rec['point']} ({vals}): {rec.get('status')}"
              + (f" ({rec.get('reason')})" if rec.get("status") != "success" else "")
              + (f"; floors missed:{why}" if why else ""), flush=True)

    try:
        with open_backend(jobs=args.jobs, dask=args.dask) as be:
            print(f"on {be.describe()}")
            result = run_sweep(out, recipe, mode, spec, be,
                               path="port" if args.via_port else "fast",
                               baseline=not args.no_baseline, keep_runs=args.keep_runs,
                               table_format=fmt, batch=args.batch, on_record=progress)
    except SweepError as exc:
        raise RecipeError(str(exc)) from None
    print(f"points: {result.n_done} of {result.n_points} done ({result.n_run} run now, "
          f"{result.n_failed} not successful), wall {result.wall_s:.1f} s")
    if not args.no_plots and result.n_done:
        from smarig.plots.sweep import write_plots
        from smarig.report.sweep import write_summary

        write_plots(out)
        print(f"summary: {write_summary(out)}")
    print(f"results: {out}")
    if result.interrupted or result.n_done < result.n_points:
        print(f"interrupted: the finished points are kept; resume with the same command "
              f"and --out {out}", file=sys.stderr)
        return EXIT_ABORTED
    return EXIT_OK
