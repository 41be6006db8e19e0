"""``smarig compare RUN_A RUN_B ... [--baseline-runs K] [--out PNG] [--json]``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compare",
        help="overlay runs aligned on heating start; cycle-time improvement",
        description="Side-by-side analysis figures (means per wire) and the improvement "
        "in cycle time over the baseline, thesis eq. 4-8: "
        "(T_binary - T_new) / T_binary * 100 %%.",
    )
    p.add_argument("runs", nargs="+", help="run directories; the first is the baseline")
    p.add_argument(
        "--baseline-runs",
        type=int,
        default=1,
        metavar="K",
        help="the first K runs form the baseline, pooled by wire (default 1)",
    )
    p.add_argument(
        "--out",
        help="PNG of the overlaid displacements (default: compare-A-vs-B.png beside the runs, "
        "in the first run's parent directory, e.g. runs/)",
    )
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")
    p.set_defaults(func=compare)


def compare(args: argparse.Namespace) -> int:
    from smarig.analysis.compare import FIGURES, compare_runs
    from smarig.plots import plot_compare
    from smarig.record import read_run

    runs = [read_run(r) for r in args.runs]
    if args.out is None:
        first = Path(args.runs[0]).resolve()
        names = "-vs-".join(Path(r).resolve().name for r in args.runs)
        args.out = str(Path(args.runs[0]).parent / f"compare-{names}.png")
        if len(args.out) > 200:  # many runs: keep the name short
            args.out = str(first.parent / f"compare-{first.name}-and-{len(args.runs) - 1}.png")
    cmp = compare_runs(runs, args.baseline_runs)
    plot_compare(runs, [e["heat_start_s"] for e in cmp.runs], args.out)
    if args.json:
        print(json.dumps(cmp.as_dict(), indent=2))
        return 0
    cols = [(Path(e["run"]).name, w, m) for e in cmp.runs for w, m in e["wires"].items()]
    head = ["figure"] + [f"{name}:{w}" for name, w, _ in cols]
    rows = [
        [k] + ["-" if k not in m else f"{m[k]:.3f}" for _, _, m in cols]
        for k in ("n_cycles", *FIGURES)
    ]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    for r in [head, *rows] if cols else []:  # tracking runs have no cycle table
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
    for imp in cmp.improvements:
        name = Path(imp["run"]).name
        if "rmse_ratio" in imp:
            base = Path(cmp.runs[0]["run"]).name
            print(f"{name}: tracking RMSE {imp['rmse_mm']:.4f} mm (max {imp['max_err_mm']:.4f} mm) "
                  f"against {base}'s {imp['baseline_rmse_mm']:.4f} mm: x{imp['rmse_ratio']}")
            continue
        per = (
            ", ".join(f"{w} {v:+.1f} %" for w, v in imp["per_wire_pct"].items()) or "no common wire"
        )
        if "improvement_pct" in imp:
            pct = imp["improvement_pct"]
            print(
                f"{name}: cycle time {imp['cycle_s']:.2f} s against {imp['baseline_cycle_s']:.2f} s: "
                f"{abs(pct):.1f} % {'faster' if pct >= 0 else 'slower'} "
                f"(eq. 4-8 improvement {pct:+.1f} %; per wire: {per})"
            )
        else:
            print(f"{name}: {per}")
    print(f"figure: {args.out}")
    return 0
