"""``smarig plot RUN_DIR [--out DIR] [--follow]``: PNG figures of a run, like the thesis's."""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plot",
        help="PNG figures of a run (time plots, loops, states)",
        description="Writes timeseries.png, states.png, r_disp_loop.png and, for "
        "profile runs, v_disp_loops.png into RUN_DIR/plots (or --out).",
    )
    p.add_argument("run_dir", help="run directory")
    p.add_argument("--out", help="output folder (default: RUN_DIR/plots)")
    p.add_argument(
        "--follow",
        action="store_true",
        help="redraw about every --interval s while another process writes the run, "
        "until summary.json appears",
    )
    p.add_argument("--interval", type=float, default=1.0, help="redraw period with --follow, s")
    p.set_defaults(func=plot)


def _draw(run_dir: str, out: Path, progress: bool = False) -> list[Path]:
    import sys

    from smarig.plots import plot_run
    from smarig.record import read_run

    t0 = time.monotonic()

    def step(path: Path) -> None:
        print(f"plot [{time.monotonic() - t0:4.1f} s] drawing {path.name}", file=sys.stderr,
              flush=True)

    if progress:
        print(f"plot: reading {run_dir}", file=sys.stderr, flush=True)
    run = read_run(run_dir)
    return plot_run(run, out, progress=step if progress else lambda p: None)


def plot(args: argparse.Namespace) -> int:
    from smarig.errors import AnalysisError

    out = Path(args.out) if args.out else Path(args.run_dir) / "plots"
    if args.follow:
        summary = Path(args.run_dir) / "summary.json"
        frames = 0
        while True:
            done = summary.exists()
            try:
                paths = _draw(args.run_dir, out)
                frames += 1
                print(
                    f"\rredrawn {frames} time(s): {len(paths)} figure(s) in {out}",
                    end="",
                    flush=True,
                )
            except AnalysisError as exc:  # not enough frames yet
                if done:
                    raise
                print(f"\rwaiting: {exc}", end="", flush=True)
            if done:
                print()
                break
            time.sleep(args.interval)
    else:
        paths = _draw(args.run_dir, out, progress=True)
    for p in paths:
        print(p)
    return 0
