"""``smarig fit RUN_DIR [RUN_DIR ...] [--base PRESET] --out WIRE.yaml``: identify a wire from runs.

Writes WIRE.yaml (a preset :func:`smarig.plant.load_preset_file` reads, with
the fit's provenance as a comment block), WIRE.report.txt and WIRE.report.png
(measured against fitted displacement and resistance, and the loops). See
docs/fitting.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from smarig.plant import WireParams


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit", help="fit the plant parameters of one wire to recorded runs")
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run directories of the same wire")
    p.add_argument(
        "--base",
        default=None,
        help="preset (sma1, sma2, ch6) or preset YAML file to start from and take fixed "
        "parameters from (default: the runs' recipe preset, else sma1)",
    )
    p.add_argument("--out", required=True, metavar="WIRE.yaml", help="fitted preset file to write")
    p.add_argument(
        "--free",
        default=None,
        metavar="A,B,C",
        help="free parameters, WireParams names (field[k] for table entries); "
        "default: see docs/fitting.md; '+name' adds to and '-name' removes from it",
    )
    p.add_argument("--wire", default=None, help="wire to fit (default: the only heated wire)")
    p.add_argument(
        "--ambient",
        type=float,
        default=None,
        metavar="C",
        help="ambient temperature of the runs, °C (default: from run.yaml)",
    )
    p.add_argument("--starts", type=int, default=2, help="optimiser starts (default 2)")
    p.add_argument("--jobs", type=int, default=None,
                   help="run the starts in a joblib pool of this many processes (the result "
                        "is the serial one; default: one after the other)")
    p.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="run the starts on dask.distributed: tcp://SCHEDULER:8786 or 'local'")
    p.add_argument(
        "--keep-undetermined",
        action="store_true",
        help="keep fitted values of undetermined parameters (default: fix them at the base)",
    )
    p.add_argument("--no-figure", action="store_true", help="skip the PNG report")
    p.add_argument("--json", action="store_true", help="print the provenance as JSON on stdout")
    p.set_defaults(func=run_fit)


def _free(spec: str | None, base: WireParams) -> list[str] | None:
    from smarig.fit.space import default_free, expand

    if spec is None:
        return None
    items = [s.strip() for s in spec.split(",") if s.strip()]
    if items and all(s[0] in "+-" for s in items):
        names = default_free(base)
        for s in items:
            more = expand([s[1:]], base)
            if s[0] == "+":
                names += [n for n in more if n not in names]
            else:
                names = [n for n in names if n not in more]
        return names
    return items


def _base(arg: str | None, runs: list[str]) -> tuple[str | None, WireParams]:
    from smarig.fit.data import FitError
    from smarig.plant import PRESETS, load_preset_file
    from smarig.record import read_run

    if arg is None:
        for r in runs:
            for w in read_run(r).run_meta.wires:
                p = w.get("preset")
                if p in PRESETS:
                    return p, PRESETS[p]
        return "sma1", PRESETS["sma1"]
    if arg in PRESETS:
        return arg, PRESETS[arg]
    if Path(arg).exists():
        wire = load_preset_file(arg)
        from smarig import yamlkeys

        data = yamlkeys.load(Path(arg).read_text(encoding="utf-8")) or {}
        return (data.get("base") if isinstance(data, dict) else None), wire
    raise FitError(
        f"--base: expected a preset name {sorted(PRESETS)} or a preset file, got {arg!r}"
    )


def _usage_base(arg: str | None, runs: list[str]) -> tuple[str | None, WireParams]:
    """``--base`` resolved, or a usage error (exit 2) naming it: an unknown preset, a
    missing file or a file whose content is not a preset. Found before any run is read
    (without ``--base`` the runs' own recipe names it: their damage stays exit 4)."""
    from smarig.errors import PlantError, RecipeError
    from smarig.fit.data import FitError

    try:
        return _base(arg, runs)
    except FitError as exc:
        raise RecipeError(str(exc)) from None
    except PlantError as exc:
        raise RecipeError(f"--base: {exc}") from None


def _usage_free(spec: str | None, base: WireParams) -> list[str] | None:
    """``--free`` expanded and checked against the base wire (names, indices, bounds),
    or a usage error (exit 2) naming the parameter, before any run is read."""
    from smarig.errors import RecipeError
    from smarig.fit.data import FitError
    from smarig.fit.space import expand, spec_for

    try:
        free = _free(spec, base)
        if free is not None:
            if not free:
                raise FitError(f"expected at least one free parameter, got {spec!r}")
            for name in expand(free, base):
                spec_for(name, base)
    except FitError as exc:
        raise RecipeError(f"--free: {exc}") from None
    return free


class _FitProgress:
    """Progress of ``smarig fit`` on stderr: the fit's own INFO records (run loaded,
    each stage, each optimiser start with its cost), prefixed by the elapsed time."""

    def __init__(self, quiet: bool) -> None:
        import logging
        import time

        self.t0 = time.monotonic()
        self.logger = logging.getLogger("smarig.fit")
        self.handler: logging.Handler | None = None
        if quiet:
            return
        outer = self

        class _H(logging.Handler):
            def emit(self, record: logging.LogRecord) -> None:
                print(f"fit [{time.monotonic() - outer.t0:5.1f} s] {record.getMessage()}",
                      file=sys.stderr, flush=True)

        self.handler = _H(logging.INFO)
        self.old_level = self.logger.level
        self.old_propagate = self.logger.propagate
        self.logger.addHandler(self.handler)
        self.logger.propagate = False  # printed once, here, not also by the root handler
        if self.logger.getEffectiveLevel() > logging.INFO:
            self.logger.setLevel(logging.INFO)

    def step(self, text: str) -> None:
        if self.handler is not None:
            import time

            print(f"fit [{time.monotonic() - self.t0:5.1f} s] {text}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.handler is not None:
            self.logger.removeHandler(self.handler)
            self.logger.setLevel(self.old_level)
            self.logger.propagate = self.old_propagate
            self.handler = None


def run_fit(args: argparse.Namespace) -> int:
    prog = _FitProgress(quiet=args.json and not args.verbose)
    try:
        return _run_fit(args, prog)
    finally:
        prog.close()


def _run_fit(args: argparse.Namespace, prog: _FitProgress) -> int:
    from smarig.errors import RecipeError
    from smarig.fit import fit, load_run, text_report, write_preset
    from smarig.fit.output import provenance
    from smarig.fit.report import figure
    from smarig.parallel import BackendError, check_dask_address
    from smarig.plant import rig_preset

    try:  # a malformed --dask is usage, found before any run is read
        check_dask_address(args.dask)
    except BackendError as exc:
        raise RecipeError(str(exc)) from None
    if args.starts < 1:
        raise RecipeError(f"--starts: expected at least 1 optimiser start, got {args.starts}")
    if args.jobs is not None and args.jobs < 1:
        raise RecipeError(f"--jobs: expected at least 1 process, got {args.jobs}")
    if args.ambient is not None and not math.isfinite(args.ambient):
        raise RecipeError(f"--ambient: expected a temperature in °C, got {args.ambient}")
    base_name, base = _usage_base(args.base, args.runs)
    free = _usage_free(args.free, base)
    base_rig = rig_preset(base_name) if base_name else None
    data = [load_run(r, args.wire, ambient_c=args.ambient, base_rig=base_rig) for r in args.runs]
    from smarig.fit import default_free
    from smarig.parallel import Backend, open_backend

    nfree = len(default_free(base) if free is None else free)
    prog.step(f"fitting {nfree} parameter(s) to {len(data)} run(s), {args.starts} "
              "optimiser start(s)")
    backend = (open_backend(jobs=args.jobs, dask=args.dask)
               if args.jobs is not None or args.dask else Backend())
    with backend:
        result = fit(
            data,
            base,
            free,
            n_starts=args.starts,
            fix_undetermined=not args.keep_undetermined,
            backend=backend if backend.workers > 1 else None,
        )
    out = Path(args.out)
    write_preset(result, out, base_name=base_name, command=["smarig", *sys.argv[1:]])
    stem = out.with_suffix("")
    txt = text_report(result)
    Path(f"{stem}.report.txt").write_text(txt + "\n", encoding="utf-8")
    if not args.no_figure:
        prog.step("drawing the report figure")
        figure(result, data, f"{stem}.report.png")
    if args.json:
        prov = provenance(result, base_name)
        prov["out"] = str(out)
        print(
            json.dumps(
                prov,
                indent=2,
                default=lambda v: None if isinstance(v, float) and not math.isfinite(v) else str(v),
            )
        )
    else:
        print(txt)
        print(
            f"wrote {out}, {stem}.report.txt" + ("" if args.no_figure else f", {stem}.report.png")
        )
    return 0
