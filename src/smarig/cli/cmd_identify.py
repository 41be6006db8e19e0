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
        "--write",
        metavar="FILE",
        help="write the YAML fragment PRFC/PRDFC recipes include; an existing file is "
        "merged into: the identified wires' entries are replaced, the others kept, and "
        "the changes printed",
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

    from smarig.analysis.identify import MajorLoopRules, identify_run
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
        _write(Path(args.write), values, args.run_dir, quiet=args.json)
    return 0


def _write(path: Path, values: list, run_dir: str, quiet: bool) -> None:
    """Merge the identified wires into ``path`` (docs/analysis.md): other wires and keys
    stay; a rig fragment of ``smarig commission`` gets them in each wire's section."""
    import sys

    from smarig.recipe.rigfile import (
        leading_comments,
        merge_phase_resistances,
        phase_dict,
        read_fragment,
        write_fragment,
    )

    doc = read_fragment(path)
    new, changes = merge_phase_resistances(
        doc,
        {v.wire: phase_dict(v.r_mf_ohm, v.r_as_ohm, v.r_af_ohm, v.r_ms_ohm, v.stroke_mm)
         for v in values},
    )
    header = leading_comments(path) or (
        "Rig fragment produced by `smarig commission` (docs/operating.md); phase resistances\n"
        "of some wires updated by `smarig identify --write`.\n"
        if "commissioned" in new
        else "Phase resistances identified by `smarig identify --write` (ohm; stroke in mm),\n"
        "merged per wire: each run updates its wires' entries and keeps the others.\n"
    )
    write_fragment(path, new, header)
    out = sys.stderr if quiet else sys.stdout
    kept = [w for w in _wires(new) if w not in {v.wire for v in values}]
    print(f"wrote {path} ({', '.join(v.wire for v in values)} from {run_dir}"
          + (f"; kept {', '.join(kept)}" if kept else "") + ")", file=out)
    for line in changes:
        print(f"  {line}", file=out)
    if doc and not changes:
        print("  (no change)", file=out)


def _wires(doc: dict) -> list[str]:
    if "commissioned" in doc:
        return list(doc["commissioned"] or {})
    return list((doc.get("controller") or {}).get("phase_resistances") or {})
