"""``smarig validate RECIPE [--mode MODE] [--set K=V ...]``: check a recipe, run nothing."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="check a recipe file and print what it would run")
    p.add_argument("recipe", help="YAML recipe")
    p.add_argument("--mode", help="run mode (default: the recipe's 'mode:')")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(func=validate)


def validate(args: argparse.Namespace) -> int:
    from smarig.recipe import load_recipe
    from smarig.runner import build_controller

    loaded = load_recipe(args.recipe, mode=args.mode, overrides=args.overrides)
    build_controller(loaded)
    r = loaded.recipe
    wires = ", ".join(f"{w.name} (preset {w.preset})" if w.preset else w.name for w in r.rig.wires)
    print(f"ok: {args.recipe}: mode {loaded.mode}, {len(r.rig.wires)} wire(s): {wires}; "
          f"{r.duration_s:g} s at {r.rig.sample_rate_hz} Hz")
    from smarig.runner.interlocks import heat_warnings

    for w in [*getattr(loaded.controller, "warnings", lambda: [])(), *heat_warnings(loaded)]:
        print(f"warning: {w}")
    return 0
