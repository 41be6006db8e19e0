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
    from smarig.errors import AnalysisError
    from smarig.record import read_run

    doc = analyze_run(read_run(args.run_dir))
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"run {doc['run']}: mode {doc['mode']}, status {doc['status']}")
        if doc["cycles"]:
            print(format_table(doc["cycles"]))
        for s in doc["skipped"]:
            print(f"skipped: {s['wire']} cycle heated at {s['heat_on_s']:.2f} s: {s['reason']}")
        if doc["tracking"]:
            tr = doc["tracking"]
            print(
                "tracking: " + ", ".join(f"{k} {v}" for k, v in tr.items() if v not in ("", None))
            )
    if not doc["cycles"] and not doc["tracking"]:
        reasons = "; ".join(s["reason"] for s in doc["skipped"]) or (
            "no heating cycle (heat_on/heat_off events or duty edges) and no displacement reference"
            + (
                f" (a {doc['mode']} run has no binary cycles: see smarig plot for its loops)"
                if doc["mode"] == "profile"
                else ""
            )
        )
        raise AnalysisError(f"{args.run_dir}: nothing to analyse: {reasons}")
    return 0
