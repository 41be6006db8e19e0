"""``smarig calibrate-presets``: re-derive the sma1, sma2 and ch6 presets from the thesis figures."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate-presets",
        help="re-derive the simulated rig's presets from the thesis figures (docs/simulator.md)",
        description=(
            "Fit the sma1/sma2 thermal and kinetic constants to the calibration figures of "
            "smarig/plant/data/thesis_figures.yaml, solve their resistance lines through the "
            "corner resistances, write ch6 from the chapter 6 table, write the preset files "
            "(smarig/plant/data/presets/) and print (or write) the docs/simulator.md table."
        ),
    )
    p.add_argument("--no-loo", action="store_true", help="skip the leave-one-out predictions")
    p.add_argument(
        "--max-nfev",
        type=int,
        default=300,
        help="evaluations of the main least-squares fit (default 300)",
    )
    p.add_argument("--dry-run", action="store_true", help="fit and print, but write no preset file")
    p.add_argument(
        "--docs",
        metavar="PATH",
        default=None,
        help="replace the calibration table between the markers of this Markdown file "
        "(e.g. docs/simulator.md)",
    )
    p.set_defaults(func=calibrate_presets)


def calibrate_presets(args: argparse.Namespace) -> int:
    from smarig.plant.calibrate import run

    return run(loo=not args.no_loo, max_nfev=args.max_nfev, write=not args.dry_run, docs=args.docs)
