"""``smarig bench [--json] [--duration S] [--check]``: measure loop, frame and plant speed.

A target not met is a property of this machine as much as of the code (docs/cli.md):
the command says which, what each shortfall means for a run, and what to try; it
exits 0 (a measurement) unless ``--check`` asks for exit 1 on a shortfall."""

from __future__ import annotations

import argparse
import json
import sys

TARGETS = {
    "loop_speedup": (">=", 300.0),
    "frame_p99_ms": ("<", 1.0),
    "plant_speedup": (">=", 1000.0),
    "batch_wire_seconds_per_s": (">=", 1e6),
    # the same batch on all the machine's cores (numba threads over blocks of wires)
    "batch_wire_seconds_per_s_threads": (">=", 1e6),
    "rig_loop_speedup": (">=", 20000.0),
    # the sim:// loop on the default (node) wires against the same loop on the lumped
    # wire, measured in the same run: no slower, within the run-to-run scatter (5 %)
    "loop_ratio_vs_lumped": (">=", 0.95),
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench", help="measure the speed of the loop on sim:// and of the plant",
        description="Without NAME: the loop, frame and plant speed against their targets. "
        "With NAME: run that benchmark (smarig bench --list names them), ARGS passed on "
        "(smarig bench NAME --help: its own options).")
    p.add_argument("name", nargs="?", metavar="NAME",
                   help="a benchmark of --list to run instead (the scripts of benchmarks/)")
    p.add_argument("script_args", nargs=argparse.REMAINDER, metavar="ARGS",
                   help="its arguments")
    p.add_argument("--list", action="store_true", help="list the benchmarks NAME can be")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--duration", type=float, default=600.0,
                   help="device seconds of the simulated loop run (default 600)")
    p.add_argument("--check", action="store_true",
                   help="exit 1 if a target is not met (for CI or a bench PC's acceptance)")
    p.set_defaults(func=bench)


def bench(args: argparse.Namespace) -> int:
    from smarig.bench import run_all, run_script, scripts
    from smarig.errors import SmarigError

    if args.list:
        known = scripts()
        width = max(map(len, known), default=0)
        for name, what in known.items():
            print(f"{name:{width}s}  {what}")
        return 0
    if args.name is not None:
        if args.json or args.check:
            print("error: smarig bench NAME: --json and --check are the speed bench's; give "
                  "a script's own options after its name", file=sys.stderr)
            return 2
        try:
            return run_script(args.name, list(args.script_args))
        except SmarigError as exc:  # no such benchmark: a usage error
            print(f"error: {exc}", file=sys.stderr)
            return 2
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
    missed = [k for k, ok in met.items() if not ok]
    if not args.json:
        for k in missed:
            print(f"not met: {k}: {MEANING.get(k, 'below its target')}")
        if missed:
            print("what to do: these are this machine's figures; rerun on an idle machine "
                  "(close other programs; the load average shows what competes), compare with "
                  "the table in docs/cli.md, and only then suspect the code"
                  + ("" if args.check else "; --check exits 1 on a shortfall"))
    return 1 if missed and args.check else 0


MEANING = {
    "loop_speedup": "simulated runs take longer in wall time (a 60 s run takes 60/speedup s); "
                    "a real rig runs at its own 20 Hz and is unaffected",
    "frame_p99_ms": "the host's per-frame work occasionally exceeds 1 ms; at 20 Hz (50 ms a "
                    "frame) a real rig still has ample margin unless this nears tens of ms",
    "plant_speedup": "the plant model alone is slower than its target: simulated runs, fits and "
                     "calibrations take longer",
    "batch_wire_seconds_per_s": "the compiled plant's batch is slower: smarig fit and the "
                                "calibration take longer",
    "batch_wire_seconds_per_s_threads": "the batch on all cores is slower: large batches "
                                        "(calibration sweeps) take longer",
    "rig_loop_speedup": "one two-wire rig stepped alone is slower than its target: every "
                        "simulated run's plant share grows",
    "loop_ratio_vs_lumped": "the node-wire presets slow the sim:// loop more than expected "
                            "against the lumped preset",
}
