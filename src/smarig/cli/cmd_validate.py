"""``smarig validate RECIPE [--mode MODE] [--set K=V ...] [--duration S] [--print]``: check a
recipe as ``smarig run`` would, run nothing."""

from __future__ import annotations

import argparse

SET_HELP = (
    "override a recipe key, value parsed as YAML, e.g. --set controller.heat_s=4 or "
    "--set 'rig.wires[0].preset=sma2' (repeatable; keys as in docs/recipes.md)"
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "validate",
        help="check a recipe file (as run would) and print what it would run",
        description="Check a recipe with everything smarig run checks before it opens the "
        "port: keys, ranges, wire names, presets, heating against the interlocks, the run "
        "length. Exit 0 if it would run, 2 (with the file and key) if not.",
    )
    p.add_argument("recipe", help="YAML recipe")
    p.add_argument("--mode", help="run mode (default: the recipe's 'mode:')")
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=SET_HELP
    )
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="run length in s, as smarig run --duration (overrides duration_s)",
    )
    p.add_argument(
        "--print",
        dest="print_recipe",
        action="store_true",
        help="print the effective recipe (includes, --set and --duration applied) as YAML",
    )
    p.set_defaults(func=validate)


def validate(args: argparse.Namespace) -> int:
    import sys

    import yaml

    from smarig.recipe import load_recipe
    from smarig.recipe.checks import duration_override, recipe_warnings
    from smarig.runner import build_controller

    overrides = [*args.overrides, *duration_override(args.duration)]
    loaded = load_recipe(args.recipe, mode=args.mode, overrides=overrides)
    build_controller(loaded)
    r = loaded.recipe
    from smarig.runner.interlocks import heat_warnings

    # every check before "ok": a heat budget that cannot be built is an error, not an ok
    extra: list[str] = []
    if loaded.mode == "tracking":
        from smarig.runner.closed_loop import tracking_warnings

        extra = tracking_warnings(loaded)
    warnings = [*recipe_warnings(loaded), *heat_warnings(loaded), *extra]
    wires = ", ".join(f"{w.name} (preset {w.preset})" if w.preset else w.name for w in r.rig.wires)
    out = sys.stderr if args.print_recipe else sys.stdout
    print(f"ok: {args.recipe}: mode {loaded.mode}, {len(r.rig.wires)} wire(s): {wires}; "
          f"{r.duration_s:g} s at {r.rig.sample_rate_hz} Hz", file=out)
    for w in warnings:
        print(f"warning: {w}", file=out)
    if args.print_recipe:
        print(yaml.safe_dump(loaded.data, sort_keys=False, default_flow_style=None), end="")
    return 0
