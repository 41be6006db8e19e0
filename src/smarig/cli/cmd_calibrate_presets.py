"""``smarig calibrate-presets``: re-derive the sma1, sma2 and ch6 presets from the thesis figures."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate-presets",
        help="re-derive the simulated rig's presets from the thesis figures (docs/simulator.md)",
        description=(
            "Fit the sma1/sma2 thermal and kinetic constants to the calibration figures of "
            "smarig/plant/data/thesis_figures.yaml, solve their resistance lines through the "
            "corner resistances, write ch6 from the chapter 6 table, write the preset files "
            "(smarig/plant/data/presets/) and print (or write) the docs/simulator.md table."
        ),
    )
    p.add_argument("--no-loo", action="store_true", help="skip the leave-one-out predictions")
    p.add_argument(
        "--max-nfev",
        type=int,
        default=300,
        help="evaluations of the main least-squares fit (default 300)",
    )
    p.add_argument("--dry-run", action="store_true", help="fit and print, but write no preset file")
    p.add_argument(
        "--docs",
        metavar="PATH",
        default=None,
        help="replace the calibration table between the markers of this Markdown file "
        "(e.g. docs/simulator.md)",
    )
    p.add_argument(
        "--fix",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a variant: replace a constant the fit holds fixed (n_nodes, end_contact_w_k, "
        "...; repeatable); needs --out-dir or --dry-run",
    )
    p.add_argument(
        "--bound",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="a variant: new bounds of a fitted constant (alpha_a_per_k=5e-6:11e-6, d_af, "
        "...), or a fixed one fitted within them (latent_heat_j_kg=12000:25000); "
        "repeatable; needs --out-dir or --dry-run",
    )
    p.add_argument(
        "--out-dir",
        metavar="DIR",
        default=None,
        help="write the preset files here instead of over the shipped ones "
        "(rehearse them: sim://?wires=file:DIR/sma1_nodes.yaml,file:DIR/sma2_nodes.yaml)",
    )
    p.set_defaults(func=calibrate_presets)


def calibrate_presets(args: argparse.Namespace) -> int:
    from smarig.errors import PlantError, RecipeError
    from smarig.plant.calibrate import run

    try:
        return run(loo=not args.no_loo, max_nfev=args.max_nfev, write=not args.dry_run,
                   docs=args.docs, fix=args.fix, bound=args.bound, out_dir=args.out_dir)
    except PlantError as exc:
        if str(exc).startswith("--"):  # a bad --fix/--bound/--docs: usage
            raise RecipeError(str(exc)) from None
        raise
