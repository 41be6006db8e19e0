"""``smarig commission --port PORT [--wires sma1,sma2] [--out FILE] [--fit]``: commission a rig.

Per wire: checks before heat, a pulse ladder to the shortest full-stroke pulse, its
phase resistances (identify's code), the hold duty from a hold scan; the result is
merged into a rig fragment that PRFC and PRDFC recipes include (docs/operating.md,
"Commissioning").
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from smarig.errors import RecipeError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "commission",
        help="commission a rig: heating time, phase resistances and hold duty per wire",
        description="Runs, per wire and with the others cold: checks before any heat, a "
        "full-voltage pulse ladder (never beyond the wire's heat budget), identify on the "
        "chosen pulse and a hold scan; writes (merges) a rig fragment recipes include. "
        "Ctrl-C stops with the heaters off; the same command continues from the finished "
        "pulses.",
    )
    p.add_argument("--port", required=True, help="serial port or URL: /dev/ttyACM0, sim://, avrsim://")
    p.add_argument("--wires", help="comma-separated wires to commission (default: every rig wire)")
    p.add_argument("--out", default="configs/rig.yaml",
                   help="rig fragment to write or merge into (default: configs/rig.yaml)")
    p.add_argument("--recipe", default=None,
                   help="recipe giving the rig (wires, shunts, calibration) and the heat budget "
                        "(default: configs/prfc.yaml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of that recipe (repeatable), e.g. "
                        "--set controller.heating.max_heat_s=8")
    p.add_argument("--work", default=None,
                   help="directory of the commissioning runs (default: runs/commission-<OUT "
                        "name>); a finished run found there is reused, not repeated")
    p.add_argument("--fresh", action="store_true",
                   help="start the chosen wires again: their earlier runs in the work "
                        "directory are moved aside (kept), not reused")
    p.add_argument("--fit", action="store_true",
                   help="also fit a plant preset per wire from its recorded pulses (smarig fit), "
                        "for rehearsing on sim://?wires=file:...")
    p.add_argument("--no-report", action="store_true", help="skip the HTML report of every pulse")
    p.set_defaults(func=commission)


class _Live:
    """One status line per run on a terminal, redrawn at most twice a second."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.tty = sys.stdout.isatty()
        self.last = 0.0

    def on_start(self, info: dict[str, Any]) -> None:
        pass

    def on_frame(self, snap: Any) -> None:
        if not self.tty:
            return
        now = time.monotonic()
        if now - self.last < 0.5:
            return
        self.last = now
        r = " ".join(f"{x:.4f}" for x in snap.r_ohm)
        print(f"\r  {self.label}: t {snap.t_s:6.1f} s  {snap.state:<10} R {r} ohm  "
              f"disp {snap.disp_mm:+.3f} mm   ", end="", flush=True)

    def on_end(self, summary: dict[str, Any]) -> None:
        if self.tty and self.last:
            print("\r" + " " * 100 + "\r", end="", flush=True)


def _say(text: str) -> None:
    print(text, flush=True)


def commission(args: argparse.Namespace) -> int:
    from smarig.cli import EXIT_ABORTED, EXIT_FAILED, EXIT_OK
    from smarig.cli.cmd_run import default_recipe
    from smarig.commission import Commissioner, CommissionError, Interrupted
    from smarig.commission.report import write_report
    from smarig.recipe import load_recipe
    from smarig.runner import StopFlag

    recipe = Path(args.recipe) if args.recipe else default_recipe("prfc")
    rig = load_recipe(recipe, overrides=args.overrides)
    wires = [w.strip() for w in args.wires.split(",") if w.strip()] if args.wires else \
        rig.recipe.wire_names()
    out = Path(args.out)
    work = Path(args.work) if args.work else Path("runs") / f"commission-{out.stem}"
    # the fragment is written at the end: a place it cannot go is found before any heating
    for what, d in (("--out", out.parent), ("--work", work)):
        try:
            d.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=d, prefix=".smarig-write-test-"):
                pass
        except OSError as exc:
            raise RecipeError(
                f"{what} {d}: cannot write there ({exc.strerror or exc}); nothing was run"
            ) from None
    if args.fresh:
        for w in wires:
            d = work / w
            k = 1
            while d.exists() and (work / f"{w}.old-{k}").exists():
                k += 1
            if d.exists():
                d.rename(work / f"{w}.old-{k}")
                _say(f"{w}: earlier runs moved to {work / f'{w}.old-{k}'}")
    stop = StopFlag()
    presses: list[float] = []

    def on_int(signum: int, frame: Any) -> None:
        now = time.monotonic()
        if presses and now - presses[-1] < 3.0:
            raise KeyboardInterrupt
        presses.append(now)
        print("\nstopping (heaters off)... finished pulses are kept; the same command "
              "continues from them", file=sys.stderr, flush=True)
        stop.set("interrupted by Ctrl-C")

    old = signal.signal(signal.SIGINT, on_int)
    old_term = signal.signal(signal.SIGTERM, lambda s, f: stop.set("terminated by SIGTERM"))
    c = Commissioner(args.port, rig, wires, work, out, stop=stop, progress=_say,
                     observer_factory=_Live,
                     command="smarig " + " ".join(sys.argv[1:]))
    t0 = time.monotonic()
    try:
        result = c.run()
    except Interrupted as exc:
        print(f"aborted: {exc}", file=sys.stderr)
        return EXIT_ABORTED
    except KeyboardInterrupt:
        print("aborted: stopped at once; heaters commanded off", file=sys.stderr)
        return EXIT_ABORTED
    except CommissionError as exc:
        print(f"commissioning stopped: {exc}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        signal.signal(signal.SIGINT, old)
        signal.signal(signal.SIGTERM, old_term)
    if not args.no_report:
        result.report = write_report(result, out.with_suffix(".report.html"))
    if args.fit:
        result.fitted = fit_presets(result, out, {w.name: w.preset for w in rig.recipe.rig.wires})
    _say(f"rig device time {result.device_s:.0f} s ({result.device_s / 60:.1f} min; "
         f"{result.new_device_s:.0f} s run now, the rest reused from {work}), wall "
         f"{time.monotonic() - t0:.0f} s")
    _say(f"rig fragment: {out}" + (f"; report: {result.report}" if result.report else ""))
    for w, p in result.fitted.items():
        _say(f"{w}: fitted preset {p} (rehearse: --port 'sim://?wires=file:{p},...')")
    _say(f"next: include it in a PRFC recipe (include: {out.name}) and "
         "smarig run prfc --port ... (docs/operating.md)")
    return EXIT_OK


def fit_presets(result: Any, out: Path, presets: dict[str, str | None] | None = None) -> dict[str, Path]:
    """``smarig fit`` on each wire's recorded pulses that moved it; a wire simulated with a
    built-in preset starts from that preset (``--base``), any other from fit's default."""
    from smarig.cli import build_parser
    from smarig.plant import PRESETS

    done = {}
    for o in result.wires:
        # not a pulse that ran on into the hold scan (a hold is not a binary pulse)
        runs = [str(d) for r, d in o.pulses if r.stroke_mm >= 0.05 and d != o.hold_run]
        if not runs:
            continue
        path = out.with_name(f"{out.stem}-{o.wire}.fit.yaml")
        base = (presets or {}).get(o.wire)
        extra = ["--base", base] if base in PRESETS else []
        args = build_parser().parse_args(
            ["fit", *runs, "--wire", o.wire, "--out", str(path), "--no-figure", *extra])
        _say(f"{o.wire}: fitting a plant preset to {len(runs)} pulses (smarig fit)...")
        args.func(args)
        done[o.wire] = path
    return done
