"""``smarig run MODE --port URL [--recipe FILE] [--out DIR] [--set K=V ...] [--duration S]
[--quiet | --plain] [--plot | --plot-file PNG]``."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from smarig.cli.cmd_validate import SET_HELP
from smarig.errors import RecipeError
from smarig.runner.signals import SECOND_PRESS_S, RunSignals

MODE_HELP = {
    "binary": "on-off heating for a set time, then free cooling (cycle and latency figures)",
    "profile": "open-loop heating-voltage waveform (loops of the plant model)",
    "prfc": "phase resistance feedback: wires take turns, each held at R_ms",
    "prdfc": "displacement tracking split over the wires, finished wires held at R_ms",
    "displacement": "plain displacement PI, the same duty on every wire",
    "tracking": "model-based displacement tracking on one wire: inverse-model feedforward, "
    "observer, PI",
}

__all__ = ["MODE_HELP", "SECOND_PRESS_S", "register", "run"]


def default_recipe(mode: str) -> Path:
    """``configs/<mode>.yaml`` in the working directory, else in the source tree; without
    one, the error lists the recipes of that mode (``smarig recipes``)."""
    from smarig.cli.cmd_recipes import find_recipes

    for base in (Path.cwd(), Path(__file__).resolve().parents[3]):
        p = base / "configs" / f"{mode}.yaml"
        if p.exists():
            return p
    same = [str(r.path) for r in find_recipes() if r.mode == mode]
    hint = f"; {mode} recipes: {', '.join(same)}" if same else ""
    raise RecipeError(f"no --recipe given and no configs/{mode}.yaml{hint} (smarig recipes)")


def register(sub: argparse._SubParsersAction) -> None:
    from smarig.runner import known_run_modes

    p = sub.add_parser(
        "run",
        help="run an experiment on a rig (real port or sim://)",
        description="Run an experiment. Every exit path commands the heaters off. After a "
        "successful run it prints the headline figures (those of smarig analyze).",
    )
    p.add_argument("mode", choices=known_run_modes(), metavar="MODE",
                   help="; ".join(f"{m}: {MODE_HELP.get(m, m)}" for m in known_run_modes()))
    p.add_argument("--port", required=True, help="serial port or URL: /dev/ttyACM0, sim://, avrsim://")
    p.add_argument("--recipe", help="YAML recipe (default: configs/<MODE>.yaml)")
    p.add_argument("--out", help="run directory (default: runs/<UTC timestamp>-<MODE>/)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help=SET_HELP)
    p.add_argument("--duration", type=float, metavar="S",
                   help="run length in s (overrides duration_s; run.yaml records it)")
    p.add_argument("--quiet", action="store_true", help="no live status, only the final lines")
    p.add_argument("--plain", action="store_true",
                   help="plain status lines even on a terminal (default: a live panel on a "
                        "terminal, plain lines otherwise)")
    p.add_argument("--plot", action="store_true",
                   help="live plot of displacement and resistances (a window; without a "
                        "display, RUN_DIR/liveplot.png); the loop never waits for it")
    p.add_argument("--plot-file", metavar="PNG",
                   help="live plot rendered to this PNG file about once a second (implies --plot)")
    p.add_argument("--allow-no-watchdog", action="store_true",
                   help="drive a board without a watchdog (the thesis's legacy sketch): a host "
                        "crash then leaves the heater on (also rig.allow_no_watchdog)")
    p.set_defaults(func=run)


# The Ctrl-C / SIGTERM / SIGHUP / SIGQUIT protocol lives with the runner
# (smarig.runner.signals); the name stays for the tests that drive it directly.
_Signals = RunSignals


class _GuardedLink:
    """The runner's link, unchanged, except that its first ``S`` (the start of the
    runner's safe stop) tells :class:`_Signals` to ignore further presses, so a
    KeyboardInterrupt can never land between ``S`` and ``D,0,...``."""

    def __init__(self, link: Any, sig: _Signals) -> None:
        self._link = link
        self._sig = sig
        self.poll = link.poll  # the hot path goes straight to the real link
        from smarig.protocol import Stop

        self._stop_type = Stop

    def send(self, cmd: Any) -> None:
        if isinstance(cmd, self._stop_type):
            self._sig.safe_stop_begun = True
        self._link.send(cmd)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._link, name)


class _StartWatch:
    """Remembers whether the run got past connecting (``on_start``): a failure before
    that is a port or device problem (exit 3), after it a failed run (exit 1). Its
    ``on_end`` (called first, once the record is closed) tells :class:`_Signals`."""

    def __init__(self, sig: _Signals | None = None) -> None:
        self.started = False
        self.sig = sig

    def on_start(self, info: dict[str, Any]) -> None:
        self.started = True
        if info.get("no_watchdog"):
            from smarig.runner.loop import NO_WATCHDOG_WARNING

            _say(f"WARNING: {NO_WATCHDOG_WARNING}. Stay at the bench and keep the supply "
                 "switch in reach.", err=True)
        for w in info.get("heat_budget_disabled", []):
            _say(f"WARNING: the heat budget of {w} is disabled (rig.wires[].heat_budget.disable): "
                 "nothing estimates its temperature in this run.", err=True)

    def on_frame(self, snap: Any) -> None:
        pass

    def on_end(self, summary: dict[str, Any]) -> None:
        if self.sig is not None:
            self.sig.record_closed = True


def _say(text: str, err: bool = False) -> None:
    """print, but a closed stdout or stderr (``| head -2``, a closed terminal) is not a
    failure of the run: the rest of the output goes to /dev/null."""
    stream = sys.stderr if err else sys.stdout
    try:
        print(text, file=stream, flush=True)
    except (BrokenPipeError, OSError, ValueError):
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, stream.fileno())
            os.close(devnull)
        except (OSError, ValueError):
            pass


def recipe_warnings(loaded: Any, port: str) -> list[str]:
    """What ``smarig validate`` warns about, plus, on a real port, wire constants that were
    not measured on it: a rig fragment commissioned on a simulated port (the shipped
    recipes include the simulated wires', configs/rigs/sim-sma.yaml), and hold duties the
    recipe sets itself, which skip learning (a real wire with another balance would
    creep or warm)."""
    from urllib.parse import urlsplit

    from smarig.recipe.checks import recipe_warnings as checked
    from smarig.runner.interlocks import heat_warnings
    from smarig.runner.loop import SIM_SCHEMES

    out = checked(loaded)
    out += heat_warnings(loaded)
    if loaded.mode == "tracking":
        from smarig.runner.closed_loop import tracking_warnings

        out += tracking_warnings(loaded)
    if urlsplit(port).scheme in SIM_SCHEMES:
        return out
    names = set(loaded.recipe.wire_names())
    sections = loaded.data.get("commissioned") or {}
    simulated = sorted(
        w for w, sec in sections.items()
        if w in names and isinstance(sec, dict)
        and urlsplit(str((sec.get("provenance") or {}).get("port", ""))).scheme in SIM_SCHEMES)
    if simulated:
        ports = sorted({str(sections[w]["provenance"]["port"]) for w in simulated})
        out.append(
            f"the rig fragment's sections of {', '.join(simulated)} were commissioned on "
            f"{', '.join(ports)}: their heating times, phase resistances and hold duties are "
            "the simulated wires', not yours; commission your rig (smarig commission --port "
            "...) and include that fragment (docs/operating.md)")
    hold = getattr(loaded.controller, "hold", None)
    for key, duties in (("hold.first_duty_per_wire", getattr(hold, "first_duty_per_wire", {})),
                        ("hold_start_duty", getattr(loaded.controller, "hold_start_duty", {}))):
        # duties the recipe itself sets (a commissioned section's are measured on a rig)
        own = {n: d for n, d in duties.items()
               if not (isinstance(sections.get(n), dict) and sections[n].get("hold_duty") == d)}
        if own:
            given = ", ".join(f"{n} {d:g}" for n, d in own.items())
            out.append(
                f"controller.{key} is set ({given} counts): holds start from these duties "
                "instead of learning them; on a real rig remove the key or set your wires' "
                "own, or commission them (docs/operating.md)"
            )
    return out


def _is_device_path(port: str) -> bool:
    return "://" not in port


def _print_ports_help(port: str, opened_no_hello: bool) -> None:
    """The ``smarig ports`` table when the port may be the wrong one: it does not exist,
    or it opened and nothing answered the hello."""
    from smarig.cli.cmd_ports import port_lines

    if not os.path.exists(port):
        print(f"{port} does not exist; serial ports present now (smarig ports):", file=sys.stderr)
    elif opened_no_hello:
        print("is it the right port? serial ports present now (smarig ports):", file=sys.stderr)
    else:
        return
    for line in port_lines():
        print(f"  {line}", file=sys.stderr)


RECORD_FILES = ("frames.csv", "events.csv", "run.yaml", "summary.json")


def _remove_empty_run_dir(run_dir: Path) -> None:
    """Remove the directory of a run whose port never opened, if it holds only the
    record's files and frames.csv has no frame (never anything else)."""
    try:
        names = {p.name for p in run_dir.iterdir()}
        if not names <= set(RECORD_FILES):
            return
        frames = run_dir / "frames.csv"
        if frames.exists() and len(frames.read_text().splitlines()) > 1:
            return
        for n in names:
            (run_dir / n).unlink()
        run_dir.rmdir()
    except OSError:
        pass


def run(args: argparse.Namespace) -> int:
    from smarig.cli import EXIT_ABORTED, EXIT_DEVICE, EXIT_FAILED, EXIT_OK
    from smarig.cli.ui.status import Fanout, make_observer
    from smarig.errors import SmarigError
    from smarig.recipe import load_recipe
    from smarig.recipe.checks import duration_override
    from smarig.record import new_run_dir
    from smarig.record.writer import check_run_dir
    from smarig.runner import Runner, StopFlag

    recipe_path = Path(args.recipe) if args.recipe else default_recipe(args.mode)
    loaded = load_recipe(recipe_path, mode=args.mode,
                         overrides=[*args.overrides, *duration_override(args.duration)])
    for w in recipe_warnings(loaded, args.port):
        _say(f"warning: {w}", err=True)
    run_dir = Path(args.out) if args.out else new_run_dir("runs", args.mode)
    existed = run_dir.exists()
    try:
        check_run_dir(run_dir)  # a run never overwrites recorded data
    except SmarigError as exc:
        raise RecipeError(str(exc)) from None
    stop = StopFlag()
    plot = None
    if args.plot or args.plot_file:
        from smarig.cli.ui.liveplot import LivePlot

        plot = LivePlot(png=args.plot_file)
    sig = _Signals(stop)
    watch = _StartWatch(sig)
    from smarig.cli.ui.plan import RunPlan

    status = make_observer(quiet=args.quiet, plain=True if args.plain else None,
                           plan=RunPlan.of(loaded))
    observer = Fanout(watch, status, plot)

    def open_guarded(url: str, **kw: Any) -> _GuardedLink:
        from smarig.transport import open_link

        return _GuardedLink(open_link(url, **kw), sig)

    runner = Runner(loaded, args.port, run_dir, duration_s=None, observer=observer,
                    stop=stop, open_link=open_guarded, command_line=["smarig", *sys.argv[1:]],
                    signals=sig, allow_no_watchdog=args.allow_no_watchdog)
    with sig:
        try:
            result = runner.run()
        finally:
            sig.finished = True  # from here on, presses cannot interrupt the report
            observer.close()  # the live views end even if the run raised
        say = _say
        s = result.summary
        say(f"status: {result.status} ({result.reason})")
        say(f"frames: {s['frames']} ({s['bad_frames']} bad), device time {s['duration_s']:.1f} s, "
            f"wall {s['wall_s']:.1f} s")
        if s.get("degraded"):
            say("degraded: " + "; ".join(s.get("degraded_reasons", [])))
        if result.status != "success" and not s.get("duties_zeroed") and runner.link is not None:
            if runner.hello is not None and runner.hello.legacy:
                _say("warning: could not command the heaters off and the legacy sketch has "
                     "no watchdog: switch the heater supply off now", err=True)
            else:
                _say("warning: could not command the heaters off; the firmware watchdog "
                     "zeroes them after watchdog_ms without commands: check the rig", err=True)
        if (result.status == "failed" and runner.link is None and not s["frames"]
                and not existed):
            _remove_empty_run_dir(result.run_dir)  # the port never opened: nothing was recorded
        else:
            say(f"results: {result.run_dir}")
        if plot is not None:
            say("live plot: the window stays open until you close it" if plot.target == "window"
                else f"live plot: {plot.target}")
        if result.status == "success":
            from smarig.cli.summary import end_of_run

            try:
                end_of_run(result.run_dir, loaded.mode)
            except (BrokenPipeError, OSError, ValueError):
                _say("")  # a closed stdout is not a failure: the rest goes to /dev/null
            return EXIT_OK
        if result.status == "aborted":
            return EXIT_ABORTED
        if not watch.started:
            _say(f"error: {result.reason}", err=True)
            if _is_device_path(args.port):
                _print_ports_help(args.port, runner.link is not None and runner.hello is None)
            return EXIT_DEVICE
        return EXIT_FAILED
