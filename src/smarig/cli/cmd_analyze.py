"""``smarig analyze RUN_DIR [--json]``: per wire, per cycle figures by the thesis's criteria."""

from __future__ import annotations

import argparse
import json

COLUMNS = (
    ("wire", "wire", "{}"), ("heat_on_s", "on s", "{:.2f}"), ("heat_off_s", "off s", "{:.2f}"),
    ("release_s", "rel s", "{:.2f}"), ("T_ab_s", "T_ab s", "{:.2f}"), ("T_bc_s", "T_bc s", "{:.2f}"),
    ("T_cd_s", "T_cd s", "{:.2f}"), ("T_df_s", "T_df s", "{:.2f}"), ("cycle_s", "cycle s", "{:.2f}"),
    ("max_disp_mm", "max mm", "{:.3f}"), ("ms_s", "ms s", "{:.2f}"), ("mf_s", "mf s", "{:.2f}"),
    ("offset_mm", "offset mm", "{:.3f}"), ("energy_j", "energy J", "{:.2f}"),
)  # fmt: skip


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "analyze",
        help="latency and cycle figures of a run (thesis chapter 3 criteria)",
        description="Per wire and per cycle: T_ab, T_bc, T_cd, T_df, cycle time, "
        "maximum displacement, heating energy; tracking figures of "
        "closed-loop runs. Exit 4 if the run cannot be analysed.",
    )
    p.add_argument("run_dir", help="run directory (frames.csv, events.csv, run.yaml)")
    p.add_argument(
        "--json", action="store_true", help="print the JSON document (a stable contract)"
    )
    p.add_argument(
        "--cycles", action="store_true",
        help="tracking runs (prdfc, displacement): also the per-cycle table and the heating "
        "periods skipped (not binary cycles; hidden by default)",
    )
    p.set_defaults(func=analyze)


def format_table(rows: list[dict], columns=COLUMNS, left: bool = False) -> str:
    """Plain-text table of dict rows (numbers right-aligned; ``left``: text columns
    left-aligned)."""
    head = [c[1] for c in columns]
    body = [[("-" if r.get(k) is None else f.format(r[k])) for k, _, f in columns] for r in rows]
    widths = [
        max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)
    ]
    def just(c: str, w: int) -> str:
        return c.ljust(w) if left else c.rjust(w)

    lines = ["  ".join(just(h, w) for h, w in zip(head, widths, strict=True)).rstrip()]
    lines += ["  ".join(just(c, w) for c, w in zip(b, widths, strict=True)).rstrip() for b in body]
    return "\n".join(lines)


def analyze(args: argparse.Namespace) -> int:
    from smarig.analysis.runs import analyze_run
    from smarig.cli.summary import TRACKING_MODES, headline, quiet_analysis
    from smarig.errors import AnalysisError
    from smarig.record import read_run

    run = read_run(args.run_dir)
    tracking_run = run.mode in TRACKING_MODES
    # a tracking run's many short heating periods are not binary cycles: their per-cycle
    # warnings are noise unless asked for (--cycles, or -v)
    with quiet_analysis(tracking_run and not args.cycles and not args.verbose):
        doc = analyze_run(run)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"run {doc['run']}: mode {doc['mode']}, status {doc['status']}")
        show_cycles = not tracking_run or args.cycles
        if doc["cycles"] and show_cycles:
            print(format_table(doc["cycles"]))
        if show_cycles:
            for s in doc["skipped"]:
                print(f"skipped: {s['wire']} cycle heated at {s['heat_on_s']:.2f} s: "
                      f"{s['reason']}")
        if doc["tracking"]:
            tr = doc["tracking"]
            print(
                "tracking: " + ", ".join(f"{k} {v}" for k, v in tr.items() if v not in ("", None))
            )
        if tracking_run and not args.cycles and (doc["cycles"] or doc["skipped"]):
            n = len(doc["cycles"]) + len(doc["skipped"])
            print(f"({n} heating periods of the tracking controller not tabled: they are not "
                  "binary cycles; --cycles shows them)")
        if doc["cycles"] or doc["tracking"]:
            print("headline:")
            for line in headline(doc, run):
                print(f"  {line}")
    if not doc["cycles"] and not doc["tracking"]:
        if doc["mode"] == "profile":
            reasons = (
                "a profile run has no binary cycles (no heat_on/heat_off events); "
                f"smarig plot {args.run_dir} draws its displacement-voltage loops"
            )
        else:
            reasons = "; ".join(headline(doc, run))
        raise AnalysisError(f"{args.run_dir}: nothing to analyse: {reasons}")
    return 0
