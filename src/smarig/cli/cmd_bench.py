"""``smarig bench [--json] [--duration S]``: measure loop, frame and plant speed."""

from __future__ import annotations

import argparse
import json

TARGETS = {
    "loop_speedup": (">=", 300.0),
    "frame_p99_ms": ("<", 1.0),
    "plant_speedup": (">=", 1000.0),
    "batch_wire_seconds_per_s": (">=", 1e6),
    "rig_loop_speedup": (">=", 20000.0),
    # the sim:// loop on the default (node) wires against the same loop on the lumped
    # wire, measured in the same run: no slower, within the run-to-run scatter (5 %)
    "loop_ratio_vs_lumped": (">=", 0.95),
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="measure the speed of the loop on sim:// and of the plant")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--duration", type=float, default=600.0,
                   help="device seconds of the simulated loop run (default 600)")
    p.set_defaults(func=bench)


def bench(args: argparse.Namespace) -> int:
    from smarig.bench import run_all

    res = run_all(args.duration)
    met = {}
    for k, (op, target) in TARGETS.items():
        v = res[k]
        met[k] = v >= target if op == ">=" else v < target
    res["targets_met"] = met
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        for k, v in res.items():
            if k == "targets_met":
                continue
            t = TARGETS.get(k)
            mark = "" if t is None else f"   (target {t[0]} {t[1]:g}: {'met' if met[k] else 'NOT met'})"
            print(f"{k:28s} {v:12.4g}{mark}")
    return 0
