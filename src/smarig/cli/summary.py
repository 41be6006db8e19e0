"""What ``smarig run`` prints after a run: the headline figures of
:mod:`smarig.report.headline` (the analysis's code) and where to look next."""

from __future__ import annotations

from typing import Any

from smarig.report.headline import (  # noqa: F401 - re-exported for the commands
    TRACKING_MODES,
    headline,
    one_figure,
    quiet_analysis,
    wire_means,
)


def run_headline(run_dir: Any) -> tuple[list[str], dict[str, Any] | None]:
    """(lines, doc) for a run directory; an analysis error becomes one line."""
    from smarig.analysis.runs import analyze_run
    from smarig.errors import SmarigError
    from smarig.record import read_run

    try:
        run = read_run(run_dir)
        with quiet_analysis():
            doc = analyze_run(run)
    except SmarigError as exc:
        return [f"no figures: {exc}"], None
    return headline(doc, run), doc


def end_of_run(run_dir: Any, mode: str, stream: Any = None) -> None:
    """What ``smarig run`` prints after a successful run: the headline figures and
    where to look next."""
    import sys

    out = stream or sys.stdout
    lines, _ = run_headline(run_dir)
    for line in lines:
        print(f"  {line}", file=out)
    nxt = [f"smarig plot {run_dir}", f"smarig report {run_dir}"]
    if mode != "profile":
        nxt.insert(0, f"smarig analyze {run_dir}")
    print("next: " + "; ".join(nxt), file=out)
