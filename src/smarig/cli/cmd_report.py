"""``smarig report RUN_DIR [--out FILE]``: one self-contained HTML report (figures embedded)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report", help="one self-contained HTML file with the figures and tables of a run"
    )
    p.add_argument("run_dir", help="run directory")
    p.add_argument("--out", help="HTML file (default: RUN_DIR/report.html)")
    p.set_defaults(func=report)


def report(args: argparse.Namespace) -> int:
    from smarig.record import read_run
    from smarig.report import write_report

    out = Path(args.out) if args.out else Path(args.run_dir) / "report.html"
    print(write_report(read_run(args.run_dir), out))
    return 0
