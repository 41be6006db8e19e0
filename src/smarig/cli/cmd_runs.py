"""``smarig runs [DIR] [--mode M] [--status S] [--since WHEN] [--json]``: past runs.

One row per run directory under DIR (default ``runs/``; any directory holding a
run.yaml or summary.json, one level down, or DIR itself): start time (UTC), mode,
port, status, device-time duration and one headline figure of the mode (those of
the end-of-run summary: the mean cycle time of binary and PRFC runs, the RMSE of
tracking runs, the maximum displacement of profile runs), newest last.
"""

from __future__ import annotations

import argparse
import json
import re
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any

from smarig.errors import RecipeError

if TYPE_CHECKING:
    from smarig.record.meta import RunMeta

STATUSES = ("success", "aborted", "failed", "incomplete")


def parse_since(text: str, now: datetime | None = None) -> datetime:
    """``2026-12-17``, ``2026-12-17T18:00`` (UTC unless it says otherwise) or an age:
    ``30m``, ``2h``, ``3d``, ``1w``."""
    now = now or datetime.now(timezone.utc)
    m = re.fullmatch(r"(\d+(?:\.\d+)?)\s*([mhdw])", text.strip())
    if m:
        unit = {"m": "minutes", "h": "hours", "d": "days", "w": "weeks"}[m.group(2)]
        return now - timedelta(**{unit: float(m.group(1))})
    try:
        t = datetime.fromisoformat(text.strip())
    except ValueError:
        raise RecipeError(
            f"--since {text}: expected a date (2026-12-17), a UTC time "
            "(2026-12-17T18:00) or an age (30m, 2h, 3d, 1w)"
        ) from None
    return t if t.tzinfo else t.replace(tzinfo=timezone.utc)


def _read_json(p: Path) -> dict:
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError):
        return {}
    return d if isinstance(d, dict) else {}


def _read_meta(p: Path) -> RunMeta:
    from smarig.errors import SmarigError
    from smarig.recipe import read_yaml
    from smarig.record.meta import RunMeta

    try:
        return RunMeta.from_dict(read_yaml(p), str(p))
    except SmarigError:
        return RunMeta()


def _run_dirs(root: Path) -> list[Path]:
    def is_run(d: Path) -> bool:
        return (d / "run.yaml").is_file() or (d / "summary.json").is_file()

    if is_run(root):
        return [root]
    return [d for d in sorted(root.iterdir()) if d.is_dir() and is_run(d)]


def run_row(d: Path, figures: bool = True) -> dict[str, Any]:
    """The row of one run directory (``figure`` computed by the end-of-run code)."""
    from smarig.record.meta import RunMeta

    meta = _read_meta(d / "run.yaml") if (d / "run.yaml").is_file() else RunMeta()
    summ = _read_json(d / "summary.json")
    start = summ.get("start_time") or meta.start_time
    row: dict[str, Any] = {
        "run": str(d),
        "start_time": start,
        "mode": "?" if meta.mode is None else meta.mode,
        "port": "" if meta.port is None else meta.port,
        "status": summ.get("status", "incomplete"),
        "reason": summ.get("reason", "no summary.json: the run did not finish"),
        "duration_s": summ.get("duration_s"),
        "figure": "-",
    }
    if figures and row["status"] in ("success", "aborted") and (d / "frames.csv").is_file():
        from smarig.cli.summary import one_figure, quiet_analysis
        from smarig.errors import SmarigError

        try:
            from smarig.analysis.runs import analyze_run
            from smarig.record import read_run

            run = read_run(d)
            with quiet_analysis():
                doc = analyze_run(run)
            row["figure"] = one_figure(doc, run)
        except SmarigError:
            row["figure"] = "-"
    return row


def _when(s: str | None) -> datetime | None:
    if not s:
        return None
    try:
        t = datetime.fromisoformat(s)
    except ValueError:
        return None
    return t if t.tzinfo else t.replace(tzinfo=timezone.utc)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "runs",
        help="list past runs: time, mode, port, status, duration, headline figure",
        description="List the run directories under DIR (default: runs/), oldest first, with "
        "one headline figure per mode (binary, prfc: mean cycle time; prdfc, displacement: "
        "RMSE; profile: maximum displacement).",
    )
    p.add_argument("dir", nargs="?", default="runs", help="directory of runs (default: runs/)")
    p.add_argument("--mode", help="only runs of this mode")
    p.add_argument("--status", choices=STATUSES, help="only runs with this status")
    p.add_argument(
        "--since",
        metavar="WHEN",
        help="only runs started since WHEN: 2026-12-17, 2026-12-17T18:00 (UTC), or "
        "an age: 30m, 2h, 3d, 1w",
    )
    p.add_argument("--json", action="store_true", help="print a JSON list of the rows")
    p.set_defaults(func=runs)


def runs(args: argparse.Namespace) -> int:
    from smarig.cli.cmd_analyze import format_table

    root = Path(args.dir)
    if not root.is_dir():
        if args.dir == "runs" and not args.json:
            print("no runs/ directory here yet: smarig run writes runs/<UTC time>-<MODE>/")
            return 0
        raise RecipeError(f"{root}: no such directory")
    since = parse_since(args.since) if args.since else None
    rows = []
    for d in _run_dirs(root):
        row = run_row(d, figures=False)
        if args.mode and row["mode"] != args.mode:
            continue
        if args.status and row["status"] != args.status:
            continue
        when = _when(row["start_time"])
        if since is not None and (when is None or when < since):
            continue
        rows.append(run_row(d))
    rows.sort(key=lambda r: r["start_time"] or "")
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    if not rows:
        print(
            f"no runs in {root} match"
            if (args.mode or args.status or since)
            else f"no runs in {root}"
        )
        return 0
    table = [
        {
            **r,
            "start": (r["start_time"] or "-")[:19].replace("T", " "),
            "duration": "-" if r["duration_s"] is None else f"{r['duration_s']:.1f} s",
        }
        for r in rows
    ]
    cols = (
        ("start", "start (UTC)", "{}"),
        ("mode", "mode", "{}"),
        ("port", "port", "{}"),
        ("status", "status", "{}"),
        ("duration", "duration", "{}"),
        ("figure", "headline", "{}"),
        ("run", "run", "{}"),
    )
    print(format_table(table, cols, left=True))
    return 0
