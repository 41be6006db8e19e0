"""``smarig run MODE --port URL [--recipe FILE] [--out DIR] [--set K=V ...] [--duration S]``."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from smarig.errors import RecipeError


def default_recipe(mode: str) -> Path:
    """``configs/<mode>.yaml`` in the working directory, else in the source tree."""
    for base in (Path.cwd(), Path(__file__).resolve().parents[3]):
        p = base / "configs" / f"{mode}.yaml"
        if p.exists():
            return p
    raise RecipeError(f"no --recipe given and no configs/{mode}.yaml found")


def register(sub: argparse._SubParsersAction) -> None:
    from smarig.runner import known_run_modes

    p = sub.add_parser(
        "run",
        help="run an experiment on a rig (real port or sim://)",
        description="Run an experiment. Every exit path commands the heaters off.",
    )
    p.add_argument("mode", choices=known_run_modes(), help="controller to run")
    p.add_argument("--port", required=True, help="serial port or URL: /dev/ttyACM0, sim://, avrsim://")
    p.add_argument("--recipe", help="YAML recipe (default: configs/<MODE>.yaml)")
    p.add_argument("--out", help="run directory (default: runs/<UTC timestamp>-<MODE>/)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a recipe key, e.g. --set controller.heat_s=4 (repeatable)")
    p.add_argument("--duration", type=float, help="run length in s (overrides duration_s)")
    p.add_argument("--quiet", action="store_true", help="no live status, only the final lines")
    p.set_defaults(func=run)


class _Signals:
    """First Ctrl-C / SIGTERM: graceful stop. Second Ctrl-C within 3 s: stop at once
    (KeyboardInterrupt; the runner still commands duties 0)."""

    def __init__(self, stop) -> None:
        self.stop = stop
        self.first = 0.0

    def __enter__(self):
        self._old_int = signal.signal(signal.SIGINT, self._int)
        self._old_term = signal.signal(signal.SIGTERM, self._term)
        return self

    def __exit__(self, *exc) -> None:
        signal.signal(signal.SIGINT, self._old_int)
        signal.signal(signal.SIGTERM, self._old_term)

    def _int(self, signum, frame) -> None:
        now = time.monotonic()
        if self.first and now - self.first < 3.0:
            raise KeyboardInterrupt
        self.first = now
        print("\nstopping (heaters off)... press Ctrl-C again to stop at once", file=sys.stderr)
        self.stop.set("interrupted by Ctrl-C")

    def _term(self, signum, frame) -> None:
        self.stop.set("terminated by SIGTERM")


def run(args: argparse.Namespace) -> int:
    from smarig.cli import EXIT_ABORTED, EXIT_FAILED, EXIT_OK
    from smarig.recipe import load_recipe
    from smarig.errors import SmarigError
    from smarig.record import new_run_dir
    from smarig.record.writer import check_run_dir
    from smarig.runner import Runner, StopFlag
    from smarig.cli.status import make_observer

    recipe_path = Path(args.recipe) if args.recipe else default_recipe(args.mode)
    loaded = load_recipe(recipe_path, mode=args.mode, overrides=args.overrides)
    run_dir = Path(args.out) if args.out else new_run_dir("runs", args.mode)
    try:
        check_run_dir(run_dir)
    except SmarigError as exc:
        raise RecipeError(str(exc)) from None
    stop = StopFlag()
    observer = make_observer(quiet=args.quiet)
    runner = Runner(loaded, args.port, run_dir, duration_s=args.duration, observer=observer,
                    stop=stop, command_line=["smarig", *sys.argv[1:]])
    with _Signals(stop):
        result = runner.run()
    s = result.summary
    print(f"status: {result.status} ({result.reason})")
    print(f"frames: {s['frames']} ({s['bad_frames']} bad), device time {s['duration_s']:.1f} s, "
          f"wall {s['wall_s']:.1f} s")
    print(f"results: {result.run_dir}")
    if result.status == "success":
        print(f"next: smarig analyze {result.run_dir}")
        return EXIT_OK
    return EXIT_ABORTED if result.status == "aborted" else EXIT_FAILED
