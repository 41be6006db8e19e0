"""``smarig identify RUN_DIR [--json] [--write FILE]``: phase resistances from a major binary loop."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "identify",
        help="phase resistances R_mf, R_as, R_af, R_ms and stroke per wire",
        description="Reads the four corner resistances of each wire's first binary "
        "cycle (thesis chapter 4). Refuses (exit 4) a loop that is not "
        "major: overheated or too short a pulse.",
    )
    p.add_argument("run_dir", help="run directory of a binary run")
    p.add_argument(
        "--json", action="store_true", help="print the JSON document (a stable contract)"
    )
    p.add_argument(
        "--write", metavar="FILE", help="write the YAML fragment PRFC/PRDFC recipes include"
    )
    p.add_argument("--wire", action="append", dest="wires", help="only this wire (repeatable)")
    p.add_argument(
        "--max-overheat-s",
        type=float,
        help="longest heating after the resistance stopped "
        "falling before the loop counts as overheated (default 1.5 s)",
    )
    p.set_defaults(func=identify)


def identify(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from smarig.analysis.identify import MajorLoopRules, fragment_yaml, identify_run
    from smarig.record import read_run

    rules = MajorLoopRules()
    if args.max_overheat_s is not None:
        rules = replace(rules, overheat_s=args.max_overheat_s)
    values = identify_run(read_run(args.run_dir), rules, args.wires)
    if args.json:
        print(json.dumps({"wires": [v.as_json() for v in values]}, indent=2))
    else:
        for v in values:
            print(
                f"{v.wire}: R_mf {v.r_mf_ohm:.4f}  R_as {v.r_as_ohm:.4f}  R_af {v.r_af_ohm:.4f}  "
                f"R_ms {v.r_ms_ohm:.4f} ohm  stroke {v.stroke_mm:.3f} mm"
            )
    if args.write:
        Path(args.write).write_text(fragment_yaml(values), encoding="utf-8")
        if not args.json:
            print(f"wrote {args.write}")
    return 0
