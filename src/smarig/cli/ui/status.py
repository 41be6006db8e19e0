"""Live status during ``smarig run``.

Three views, chosen by :func:`make_observer`:

- :class:`RichStatus` when stderr is a terminal: a rich live panel (elapsed and
  remaining device time with a progress bar, one row per wire with state,
  filtered resistance, its reference and the duty, displacement and its
  reference, force, frame rate, bad frames, interlocks). The loop's
  :meth:`~RichStatus.on_frame` only keeps a shallow copy of the snapshot a few
  times per second; rich's own refresh thread draws it, so the control loop
  never waits for the terminal.
- :class:`PlainStatus` otherwise (CI, pipes, ``TERM=dumb``): one log line every
  few seconds of device time, no escape codes.
- nothing with ``--quiet``.

:class:`Fanout` sends the runner's callbacks to several observers (status and
live plot).
"""

from __future__ import annotations

import copy
import logging
import math
import sys
import time
from typing import Any

from smarig.runner import Snapshot
from smarig.types import PWM_MAX, SUPPLY_V

log = logging.getLogger(__name__)

__all__ = ["Fanout", "PlainStatus", "RichStatus", "make_observer", "use_rich"]

VOLTS_PER_DUTY = SUPPLY_V / PWM_MAX  # the thesis's heating voltage scale (docs/architecture.md)
BAR_WIDTH = 50  # characters


def _fmt_r(r: float | None) -> str:
    return "-" if r is None or not math.isfinite(r) else f"{r:.4f}"


def _fmt_s(s: float) -> str:
    """Seconds as ``42.0 s`` or ``3:05`` (min:s) past two minutes."""
    if s < 120:
        return f"{s:.1f} s"
    m, sec = divmod(int(round(s)), 60)
    return f"{m}:{sec:02d}"


def _known_duration(d: float | None) -> bool:
    return d is not None and math.isfinite(d) and d > 0


def _device_rate(snap: Snapshot) -> float:
    """Frames per second of device clock (the board's sample rate), 0 before two frames."""
    return (snap.frames - 1) / snap.t_s if snap.t_s > 0 and snap.frames > 1 else 0.0


def _rate_text(snap: Snapshot) -> str:
    """``20.0 Hz``, plus the host's arrival rate when it differs (virtual time)."""
    dev = _device_rate(snap)
    host = snap.frame_rate_hz
    text = f"{dev:.1f} Hz"
    if host > 0 and dev > 0 and abs(host - dev) > 0.2 * dev:
        text += f" (arriving at {host:.0f}/s wall: virtual time)"
    return text


def device_text(info: dict[str, Any]) -> str:
    """`` (smarig firmware 1.0)`` or `` (legacy thesis sketch: no watchdog, paced to 20 Hz)``."""
    h = info.get("hello")
    kind = info.get("protocol")
    if h is None or kind is None:
        return ""
    if kind == "legacy":
        return f" (legacy thesis sketch: no watchdog, paced to {h.rate_hz} Hz)"
    return f" (smarig firmware {h.firmware_version}, protocol {h.protocol_version})"


class PlainStatus:
    """One line every ``every_s`` seconds of device time, on ``stream`` (stderr).

    Lines look like::

        t=   10.0/90s pulse1of1 sma1[cooling R=1.4821 d=0] disp=+0.865mm F=3.83N frames=201 bad=0 rate=20.0Hz
    """

    def __init__(self, every_s: float = 5.0, stream: Any = None, plan: Any = None) -> None:
        from smarig.cli.ui.plan import Progress

        self.every_s = every_s
        self.stream = stream or sys.stderr
        self._next = 0.0
        self.progress = Progress(plan)

    def on_start(self, info: dict[str, Any]) -> None:
        print(f"run {info['mode']} on {info['port']}{device_text(info)} -> {info['run_dir']}",
              file=self.stream, flush=True)

    def on_frame(self, snap: Snapshot) -> None:
        self.progress.feed(snap)
        if snap.t_s < self._next:
            return
        self._next = snap.t_s + self.every_s
        wires = " ".join(
            f"{w}[{s} R={_fmt_r(r)}{'' if rr is None else f' Rref={_fmt_r(rr)}'} d={d}]"
            for w, s, r, rr, d in zip(
                snap.wires, snap.states, snap.r_ohm,
                snap.r_ref_ohm or (None,) * len(snap.wires), snap.duties, strict=False,
            )
        )
        ref = "" if snap.ref_mm is None else f" ref={snap.ref_mm:+.3f}mm"
        dur = f"{snap.duration_s:g}" if _known_duration(snap.duration_s) else "-"
        end, est = self.progress.expected_end_s(snap.t_s)
        if end is not None and (est or end != snap.duration_s):
            dur = f"{'~' if est else ''}{end:.0f}"
        lab = self.progress.label()
        lab = f" {lab.replace(' ', '')}" if lab else ""  # one token: turn3of10
        print(
            f"t={snap.t_s:7.1f}/{dur}s{lab} {wires} disp={snap.disp_mm:+.3f}mm{ref} "
            f"F={snap.force_n:.2f}N frames={snap.frames} bad={snap.bad_frames} "
            f"rate={_device_rate(snap):.1f}Hz",
            file=self.stream,
            flush=True,
        )

    def on_end(self, summary: dict[str, Any]) -> None:
        if summary.get("interlock"):
            print(f"interlock tripped: {summary['interlock']}", file=self.stream, flush=True)


class RichStatus:
    """A rich live panel, redrawn ``refresh_hz`` times per second by rich's thread.

    Parameters
    ----------
    console : rich.console.Console or None
        Where to draw (default: a console on stderr).
    refresh_hz : float, Hz
        Redraws per second.
    plan : RunPlan or None
        The run's plan, for its progress and time left.
    """

    def __init__(self, console: Any = None, refresh_hz: float = 4.0, plan: Any = None) -> None:
        from rich.console import Console

        from smarig.cli.ui.plan import Progress

        self.progress = Progress(plan)
        self.console = console or Console(stderr=True)
        self.refresh_hz = refresh_hz
        self._copy_every = 0.5 / refresh_hz
        self._next_copy = 0.0
        self._snap: Snapshot | None = None
        self._ref: Snapshot | None = None
        self.info: dict[str, Any] = {}
        self.summary: dict[str, Any] | None = None
        self._wall0 = time.monotonic()
        self._live: Any = None
        self._rehomed: list[tuple[logging.StreamHandler, Any]] = []
        self._switch = sys.getswitchinterval()

    # ------------------------------------------------------------ callbacks

    def on_start(self, info: dict[str, Any]) -> None:
        from rich.live import Live

        self.info = dict(info)
        self._wall0 = time.monotonic()
        self._live = Live(self, console=self.console, refresh_per_second=self.refresh_hz,
                          transient=False, redirect_stdout=True, redirect_stderr=True)
        original = sys.stderr
        # rich draws from its own thread; a short GIL switch interval bounds how long a
        # frame arriving mid-draw waits for the loop thread to run again (default 5 ms)
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, 0.0005))
        self._live.start()
        # log records through the stderr proxy, so they print above the panel
        for h in logging.getLogger().handlers:
            if isinstance(h, logging.StreamHandler) and h.stream is original:
                self._rehomed.append((h, original))
                h.setStream(sys.stderr)

    def on_frame(self, snap: Snapshot) -> None:
        self.progress.feed(snap)
        now = time.monotonic()
        if now >= self._next_copy:
            self._next_copy = now + self._copy_every
            self._snap = copy.copy(snap)
            self._ref = snap

    def on_end(self, summary: dict[str, Any]) -> None:
        if self._ref is not None:
            self._snap = copy.copy(self._ref)  # the last frame's numbers, not a throttled copy
        if summary.get("interlock") and self._snap is not None:
            self._snap.interlock = str(summary["interlock"])
        self.summary = dict(summary)
        live, self._live = self._live, None
        if live is None:
            return
        live.stop()  # one last draw, with the final numbers and the status
        self._restore()

    def close(self) -> None:
        """Stop drawing if :meth:`on_end` never came (the run raised); idempotent."""
        live, self._live = self._live, None
        if live is not None:
            live.stop()
            self._restore()

    def _restore(self) -> None:
        sys.setswitchinterval(self._switch)
        for h, stream in self._rehomed:
            h.setStream(stream)
        self._rehomed.clear()

    # ------------------------------------------------------------ drawing

    def __rich__(self) -> Any:
        try:
            return self._panel()
        except Exception as exc:  # noqa: BLE001 - drawn from rich's thread: never let it die
            from rich.text import Text

            return Text(f"(status view error: {type(exc).__name__}: {exc})", style="yellow")

    def _panel(self) -> Any:
        from rich.console import Group
        from rich.panel import Panel

        snap = self._snap or Snapshot(duration_s=self.info.get("duration_s") or 0.0,
                                      wires=list(self.info.get("wires", [])))
        parts = [self._header(), self._progress(snap), self._wires(snap), self._signals(snap),
                 self._interlock_line(snap)]
        if self.summary is not None:
            parts.append(self._status_line())
        title = f"smarig run {self.info.get('mode', '')}"
        return Panel(Group(*parts), title=title, title_align="left", expand=False)

    def _header(self) -> Any:
        from rich.text import Text

        return Text.assemble(("port ", "dim"), str(self.info.get("port", "")),
                             ("  ->  ", "dim"), str(self.info.get("run_dir", "")))

    def _progress(self, snap: Snapshot) -> Any:
        from rich.text import Text

        wall = time.monotonic() - self._wall0
        if self.summary is not None:
            wall = float(self.summary.get("wall_s", wall))
        if self.progress.plan is not None:
            frac, line = self.progress.text(snap.t_s, _fmt_s)
            if self.summary is not None and frac is not None:
                frac = 1.0  # finished: the plan's estimate no longer matters
            if frac is not None:
                filled = round(BAR_WIDTH * frac)
                bar = Text()
                bar.append("━" * filled, style="bold magenta" if filled < BAR_WIDTH else "bold green")
                bar.append("─" * (BAR_WIDTH - filled), style="grey42")
                bar.append(f" {100 * frac:3.0f}%")
                return Text.assemble(bar, f"\n{line} (device clock); wall {_fmt_s(wall)}")
            return Text(f"{line} (device clock, no planned end: Ctrl-C to stop); "
                        f"wall {_fmt_s(wall)}")
        d = snap.duration_s
        if not _known_duration(d):
            return Text(f"elapsed {_fmt_s(snap.t_s)} (device clock, no fixed duration: "
                        f"Ctrl-C to stop); wall {_fmt_s(wall)}")
        done = min(snap.t_s, d)
        filled = round(BAR_WIDTH * done / d)
        bar = Text()
        bar.append("━" * filled, style="bold magenta" if filled < BAR_WIDTH else "bold green")
        bar.append("─" * (BAR_WIDTH - filled), style="grey42")
        bar.append(f" {100 * done / d:3.0f}%")
        return Text.assemble(
            bar, f"\nelapsed {_fmt_s(snap.t_s)} of {_fmt_s(d)}, "
            f"{_fmt_s(max(0.0, d - snap.t_s))} left (device clock); wall {_fmt_s(wall)}")

    def _wires(self, snap: Snapshot) -> Any:
        """One row per wire, as fixed-width text (a rich Table costs ~5x more to draw)."""
        from rich.text import Text

        refs = snap.r_ref_ohm or (None,) * len(snap.wires)
        rows = []
        for k, w in enumerate(snap.wires):
            d = snap.duties[k] if k < len(snap.duties) else 0
            rows.append((
                (w, snap.states[k] if k < len(snap.states) and snap.states[k] else "-",
                 _fmt_r(snap.r_ohm[k] if k < len(snap.r_ohm) else None),
                 _fmt_r(refs[k] if k < len(refs) else None),
                 f"{d:3d}/{PWM_MAX}", f"{d * VOLTS_PER_DUTY:.2f} V"),
                d > 0,
            ))
        header = ("wire", "state", "R (ohm)", "R ref (ohm)", "duty", "heating V")
        widths = [max(len(c) for c in col) for col in zip(header, *(r for r, _ in rows),
                                                           strict=True)]

        def line(cells: tuple[str, ...]) -> str:
            return "  ".join(c.ljust(wd) if i < 2 else c.rjust(wd)
                             for i, (c, wd) in enumerate(zip(cells, widths, strict=True)))

        t = Text()
        t.append(line(header), style="bold")
        for cells, heating in rows:
            t.append("\n")
            t.append(line(cells), style="bold red" if heating else "")
        return t

    def _signals(self, snap: Snapshot) -> Any:
        from rich.text import Text

        ref = "-" if snap.ref_mm is None else f"{snap.ref_mm:+.3f} mm"
        bad_style = "bold yellow" if snap.bad_frames else ""
        return Text.assemble(
            f"displacement {snap.disp_mm:+.3f} mm (ref {ref})   force {snap.force_n:.2f} N\n",
            f"frames {snap.frames} at {_rate_text(snap)}, ",
            (f"{snap.bad_frames} bad", bad_style),
            f"   controller state {snap.state or '-'}",
        )

    def _interlock_line(self, snap: Snapshot) -> Any:
        from rich.text import Text

        tripped = snap.interlock or (self.summary or {}).get("interlock")
        if tripped:
            return Text(f"interlock TRIPPED: {tripped}", style="bold white on red")
        return Text("interlocks armed, none tripped", style="green")

    def _status_line(self) -> Any:
        from rich.text import Text

        s = self.summary or {}
        status = str(s.get("status", ""))
        style = {"success": "bold green", "aborted": "bold yellow"}.get(status, "bold red")
        heaters = "heaters commanded off" if s.get("duties_zeroed") else \
            "could NOT command the heaters off: check the rig (the firmware watchdog zeroes them)"
        return Text.assemble((f"{status}", style), f": {s.get('reason', '')}; {heaters}")


class Fanout:
    """Forward every callback to each observer in turn (e.g. status, then live plot).

    A view must never end an experiment: an observer that raises is logged once and
    dropped, and the run goes on without it.
    """

    def __init__(self, *observers: Any) -> None:
        self.observers = [o for o in observers if o is not None]
        self._frame = [o.on_frame for o in self.observers]

    def _drop(self, o: Any, where: str, exc: Exception) -> None:
        log.warning("live view %s failed in %s (%s: %s); the run goes on without it",
                    type(o).__name__, where, type(exc).__name__, exc)
        self.observers = [x for x in self.observers if x is not o]
        self._frame = [x.on_frame for x in self.observers]

    def on_start(self, info: dict[str, Any]) -> None:
        for o in list(self.observers):
            try:
                o.on_start(info)
            except Exception as exc:  # noqa: BLE001 - see the class docstring
                self._drop(o, "on_start", exc)

    def on_frame(self, snap: Snapshot) -> None:
        for i, f in enumerate(self._frame):
            try:
                f(snap)
            except Exception as exc:  # noqa: BLE001 - see the class docstring
                self._drop(self.observers[i], "on_frame", exc)
                return  # the list changed; the others see the next frame

    def on_end(self, summary: dict[str, Any]) -> None:
        for o in list(self.observers):
            try:
                o.on_end(summary)
            except Exception as exc:  # noqa: BLE001 - see the class docstring
                self._drop(o, "on_end", exc)

    def close(self) -> None:
        """Call ``close()`` on each observer that has one (after the run, on every path)."""
        for o in self.observers:
            close = getattr(o, "close", None)
            if close is not None:
                try:
                    close()
                except Exception as exc:  # noqa: BLE001
                    log.warning("closing live view %s: %s", type(o).__name__, exc)


def use_rich(stream: Any = None) -> bool:
    """Whether a live panel can be drawn on ``stream`` (stderr): a terminal, not ``TERM=dumb``.

    rich's own detection is used, so ``FORCE_COLOR``/``TTY_COMPATIBLE`` and the
    like behave as rich documents.
    """
    from rich.console import Console

    c = Console(file=stream or sys.stderr)
    return c.is_terminal and not c.is_dumb_terminal


def make_observer(quiet: bool = False, plain: bool | None = None, stream: Any = None,
                  extra: Any = None, plan: Any = None) -> Any:
    """The status observer for ``smarig run``.

    Parameters
    ----------
    quiet : bool
        No live status at all (``extra`` is still returned).
    plain : bool or None
        Force plain lines (True) or the rich panel (False); None: rich when
        ``stream`` is a terminal.
    stream : file or None
        Where the status goes (default stderr).
    extra : observer or None
        Another observer to feed as well (the live plot).
    plan : smarig.cli.ui.plan.RunPlan or None
        The recipe's plan, for progress and time left (default: against duration_s).

    Returns
    -------
    observer or None
    """
    status: Any = None
    if not quiet:
        stream = stream or sys.stderr
        if plain is None:
            plain = not use_rich(stream)
        if plain:
            status = PlainStatus(stream=stream, plan=plan)
        else:
            from rich.console import Console

            status = RichStatus(console=Console(file=stream), plan=plan)
    if status is None:
        return extra
    if extra is None:
        return status
    return Fanout(status, extra)
