"""``smarig recipes [DIR] [--mode MODE] [--json]``: the recipes in ``configs/`` with each
one's mode, run length and one-line description (its ``description:``)."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass
from pathlib import Path


@dataclass(frozen=True)
class RecipeInfo:
    path: Path
    mode: str
    duration_s: float | None
    description: str


def configs_dir() -> Path:
    """``configs/`` in the working directory, else the source tree's."""
    here = Path("configs")
    if here.is_dir():
        return here
    return Path(__file__).resolve().parents[3] / "configs"


def find_recipes(directory: Path | None = None) -> list[RecipeInfo]:
    """Top-level ``*.yaml`` of ``directory`` that name a mode (fragments such as
    ``rigs/phase_resistances.yaml`` live in subdirectories and are not recipes)."""
    from smarig.errors import RecipeError
    from smarig.recipe import read_yaml

    d = directory if directory is not None else configs_dir()
    out = []
    for p in sorted(d.glob("*.yaml")):
        try:
            data = read_yaml(p)
        except RecipeError as exc:
            out.append(RecipeInfo(p, "?", None, f"(unreadable: {exc})"))
            continue
        if not isinstance(data, dict) or "mode" not in data:
            continue
        dur = data.get("duration_s")
        out.append(
            RecipeInfo(
                p,
                str(data["mode"]),
                float(dur) if isinstance(dur, int | float) else None,
                str(data.get("description", "")).strip(),
            )
        )
    return out


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "recipes",
        help="list the recipes in configs/ with their mode and description",
        description="List the recipes (top-level *.yaml with a 'mode:') of DIR (default: "
        "./configs, else the source tree's), with mode, duration_s and description.",
    )
    p.add_argument("dir", nargs="?", help="directory of recipes (default: configs/)")
    p.add_argument("--mode", help="only recipes of this mode")
    p.add_argument("--json", action="store_true", help="print a JSON list")
    p.set_defaults(func=recipes)


def recipes(args: argparse.Namespace) -> int:
    from smarig.cli.cmd_analyze import format_table
    from smarig.errors import RecipeError

    d = Path(args.dir) if args.dir else configs_dir()
    if not d.is_dir():
        raise RecipeError(f"{d}: no such directory")
    found = [r for r in find_recipes(d) if args.mode is None or r.mode == args.mode]
    if args.json:
        print(json.dumps([{**asdict(r), "path": str(r.path)} for r in found], indent=2))
        return 0
    if not found:
        print(f"no recipes in {d}" + (f" of mode {args.mode}" if args.mode else ""))
        return 0
    rows = [
        {
            "recipe": str(r.path),
            "mode": r.mode,
            "duration": "-" if r.duration_s is None else f"{r.duration_s:g} s",
            "description": r.description,
        }
        for r in found
    ]
    cols = (
        ("recipe", "recipe", "{}"),
        ("mode", "mode", "{}"),
        ("duration", "duration", "{}"),
        ("description", "description", "{}"),
    )
    print(format_table(rows, cols, left=True))
    print(
        "run one: smarig run MODE --port sim:// --recipe RECIPE (smarig validate RECIPE "
        "checks it first)"
    )
    return 0
