"""``smarig run MODE --port URL [--recipe FILE] [--out DIR] [--set K=V ...] [--duration S]
[--quiet | --plain] [--plot | --plot-file PNG]``."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from smarig.errors import RecipeError

SECOND_PRESS_S = 3.0  # a second Ctrl-C within this many seconds stops at once


def default_recipe(mode: str) -> Path:
    """``configs/<mode>.yaml`` in the working directory, else in the source tree."""
    for base in (Path.cwd(), Path(__file__).resolve().parents[3]):
        p = base / "configs" / f"{mode}.yaml"
        if p.exists():
            return p
    raise RecipeError(f"no --recipe given and no configs/{mode}.yaml found")


def register(sub: argparse._SubParsersAction) -> None:
    from smarig.runner import known_run_modes

    p = sub.add_parser(
        "run",
        help="run an experiment on a rig (real port or sim://)",
        description="Run an experiment. Every exit path commands the heaters off.",
    )
    p.add_argument("mode", choices=known_run_modes(), help="controller to run")
    p.add_argument("--port", required=True, help="serial port or URL: /dev/ttyACM0, sim://, avrsim://")
    p.add_argument("--recipe", help="YAML recipe (default: configs/<MODE>.yaml)")
    p.add_argument("--out", help="run directory (default: runs/<UTC timestamp>-<MODE>/)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a recipe key, e.g. --set controller.heat_s=4 (repeatable)")
    p.add_argument("--duration", type=float, help="run length in s (overrides duration_s)")
    p.add_argument("--quiet", action="store_true", help="no live status, only the final lines")
    p.add_argument("--plain", action="store_true",
                   help="plain status lines even on a terminal (default: a live panel on a "
                        "terminal, plain lines otherwise)")
    p.add_argument("--plot", action="store_true",
                   help="live plot of displacement and resistances (a window; without a "
                        "display, RUN_DIR/liveplot.png); the loop never waits for it")
    p.add_argument("--plot-file", metavar="PNG",
                   help="live plot rendered to this PNG file about once a second (implies --plot)")
    p.set_defaults(func=run)


class _Signals:
    """First Ctrl-C / SIGTERM: graceful stop. Second Ctrl-C within 3 s: stop at once
    (KeyboardInterrupt; the runner still commands duties 0).

    Once the immediate stop is under way, further presses are ignored, so they
    cannot cut the heaters-off commands short. After the run, presses within 3 s
    of the previous one are swallowed too (an operator hammering Ctrl-C must not
    turn a clean abort into a traceback); later ones go to the previous handler.
    """

    def __init__(self, stop) -> None:
        self.stop = stop
        self.first = 0.0
        self.last = 0.0
        self.hard = False
        self.finished = False
        self.safe_stop_begun = False  # set by _GuardedLink when the runner sends its S
        self.record_closed = False  # set by _StartWatch.on_end: heaters off, record closed

    def __enter__(self):
        self._old_int = signal.signal(signal.SIGINT, self._int)
        self._old_term = signal.signal(signal.SIGTERM, self._term)
        return self

    def __exit__(self, *exc) -> None:
        self.finished = True
        signal.signal(signal.SIGTERM, self._old_term)
        if not self.last:
            signal.signal(signal.SIGINT, self._old_int)

    def _int(self, signum, frame) -> None:
        now = time.monotonic()
        if self.finished:
            if now - self.last < SECOND_PRESS_S:
                self.last = now
                return
            signal.signal(signal.SIGINT, self._old_int)
            if callable(self._old_int):
                self._old_int(signum, frame)
            return
        self.last = now
        if self.record_closed:
            # heaters off and record closed: only the live views are finishing (the
            # plot's last PNG); a press stops waiting for them
            print("record closed, heaters off: not waiting for the live views", file=sys.stderr)
            raise KeyboardInterrupt
        if self.hard or self.safe_stop_begun:
            print("already stopping: the heaters are being commanded off", file=sys.stderr)
            return
        if self.first and now - self.first < SECOND_PRESS_S:
            self.hard = True
            print("stopping at once (heaters off)", file=sys.stderr)
            raise KeyboardInterrupt
        self.first = now
        print(f"\nstopping (heaters off)... press Ctrl-C again within {SECOND_PRESS_S:g} s "
              "to stop at once", file=sys.stderr)
        self.stop.set("interrupted by Ctrl-C")

    def _term(self, signum, frame) -> None:
        if not self.finished:
            self.stop.set("terminated by SIGTERM")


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
        if info.get("protocol") == "legacy":
            print("warning: the board runs the thesis's legacy sketch, which has no watchdog: "
                  "if smarig stops without reaching it, the heaters stay as last commanded; "
                  "keep the heater supply switch at hand", file=sys.stderr, flush=True)

    def on_frame(self, snap: Any) -> None:
        pass

    def on_end(self, summary: dict[str, Any]) -> None:
        if self.sig is not None:
            self.sig.record_closed = True


def recipe_warnings(loaded: Any, port: str) -> list[str]:
    """What ``smarig validate`` warns about, plus, on a real port, the hold duties that
    skip learning: the shipped recipes carry the simulated wires' (docs/prfc.md,
    docs/prdfc.md), and a real wire with another balance would creep or warm."""
    from urllib.parse import urlsplit

    from smarig.runner.loop import SIM_SCHEMES

    out = list(getattr(loaded.controller, "warnings", lambda: [])())
    if urlsplit(port).scheme in SIM_SCHEMES:
        return out
    hold = getattr(loaded.controller, "hold", None)
    for key, duties in (("hold.first_duty_per_wire", getattr(hold, "first_duty_per_wire", {})),
                        ("hold_start_duty", getattr(loaded.controller, "hold_start_duty", {}))):
        if duties:
            given = ", ".join(f"{n} {d:g}" for n, d in duties.items())
            out.append(
                f"controller.{key} is set ({given} counts): holds start from these duties "
                "instead of learning them; the shipped recipes carry the simulated wires' "
                "values, so on a real rig remove the key or set your wires' own "
                "(docs/operating.md)"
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


def run(args: argparse.Namespace) -> int:
    from smarig.cli import EXIT_ABORTED, EXIT_DEVICE, EXIT_FAILED, EXIT_OK
    from smarig.cli.status import Fanout, make_observer
    from smarig.errors import SmarigError
    from smarig.recipe import load_recipe
    from smarig.record import new_run_dir
    from smarig.record.writer import check_run_dir
    from smarig.runner import Runner, StopFlag

    recipe_path = Path(args.recipe) if args.recipe else default_recipe(args.mode)
    loaded = load_recipe(recipe_path, mode=args.mode, overrides=args.overrides)
    for w in recipe_warnings(loaded, args.port):
        print(f"warning: {w}", file=sys.stderr)
    run_dir = Path(args.out) if args.out else new_run_dir("runs", args.mode)
    try:
        check_run_dir(run_dir)  # a run never overwrites recorded data
    except SmarigError as exc:
        raise RecipeError(str(exc)) from None
    stop = StopFlag()
    plot = None
    if args.plot or args.plot_file:
        from smarig.liveplot import LivePlot

        plot = LivePlot(png=args.plot_file)
    sig = _Signals(stop)
    watch = _StartWatch(sig)
    status = make_observer(quiet=args.quiet, plain=True if args.plain else None)
    observer = Fanout(watch, status, plot)

    def open_guarded(url: str, **kw: Any) -> _GuardedLink:
        from smarig.transport import open_link

        return _GuardedLink(open_link(url, **kw), sig)

    runner = Runner(loaded, args.port, run_dir, duration_s=args.duration, observer=observer,
                    stop=stop, open_link=open_guarded, command_line=["smarig", *sys.argv[1:]])
    with sig:
        try:
            result = runner.run()
        finally:
            sig.finished = True  # from here on, presses cannot interrupt the report
            observer.close()  # the live views end even if the run raised
        s = result.summary
        print(f"status: {result.status} ({result.reason})")
        print(f"frames: {s['frames']} ({s['bad_frames']} bad), device time {s['duration_s']:.1f} s, "
              f"wall {s['wall_s']:.1f} s")
        if result.status != "success" and not s.get("duties_zeroed") and runner.link is not None:
            if runner.hello is not None and runner.hello.legacy:
                print("warning: could not command the heaters off and the legacy sketch has "
                      "no watchdog: switch the heater supply off now", file=sys.stderr)
            else:
                print("warning: could not command the heaters off; the firmware watchdog "
                      "zeroes them after watchdog_ms without commands: check the rig",
                      file=sys.stderr)
        print(f"results: {result.run_dir}")
        if plot is not None:
            print("live plot: the window stays open until you close it" if plot.target == "window"
                  else f"live plot: {plot.target}")
        if result.status == "success":
            print(f"next: smarig analyze {result.run_dir}")
            return EXIT_OK
        if result.status == "aborted":
            return EXIT_ABORTED
        if not watch.started:
            print(f"error: {result.reason}", file=sys.stderr)
            if _is_device_path(args.port):
                _print_ports_help(args.port, runner.link is not None and runner.hello is None)
            return EXIT_DEVICE
        return EXIT_FAILED
