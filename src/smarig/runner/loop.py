"""The run loop: frame in -> derived signals -> controller -> command out -> record.

Every exit path (normal end, Ctrl-C, SIGTERM, exception, port loss, interlock)
commands every duty to 0 before the port closes, and the run ends with a
status ``success``, ``aborted`` or ``failed`` and a reason in summary.json.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol
from urllib.parse import parse_qsl, urlencode, urlsplit

from smarig import __version__
from smarig.control import Output
from smarig.control.heat_budget import DEFAULT_MAX_TEMP_C, HeatSupervisor
from smarig.errors import DeviceError, InterlockTripped, SmarigError, TransportError
from smarig.protocol import (
    PROTOCOL_VERSION,
    DeviceReportedError,
    ResetEvent,
    SetDuties,
    SetPulse,
    SetRate,
    SetWatchdog,
    Stop,
)
from smarig.recipe import LoadedRecipe
from smarig.record import RunWriter
from smarig.record.writer import utc_now
from smarig.runner.frame import FrameProcessor, Step
from smarig.runner.interlocks import DeviceClock, Interlocks
from smarig.runner.signals import RunSignals
from smarig.types import Flags, Frame, Hello

log = logging.getLogger(__name__)

SIM_SCHEMES = ("sim", "avrsim")


#: What the CLI and events.csv say when a board without a watchdog is driven.
NO_WATCHDOG_WARNING = (
    "this board has no watchdog: if the host crashes, hangs or loses the USB link "
    "the heater stays on at its last duty until someone unplugs the supply"
)

#: Controller end states that mean the programme was stopped for safety.
FAILED_STATES = ("cut", "failed")


class _Stopped(Exception):
    """The stop flag was set before the loop started (e.g. Ctrl-C during the hello)."""


class Status:
    SUCCESS = "success"
    ABORTED = "aborted"
    FAILED = "failed"


@dataclass
class Snapshot:
    """What a live view shows, refreshed every frame (read-only for observers)."""

    t_s: float = 0.0
    duration_s: float = 0.0
    frames: int = 0
    bad_frames: int = 0
    wires: list[str] = field(default_factory=list)
    states: tuple[str, ...] = ()
    r_ohm: tuple[float, ...] = ()
    r_ref_ohm: tuple[float | None, ...] = ()
    duties: tuple[int, ...] = ()
    disp_mm: float = 0.0
    ref_mm: float | None = None
    force_n: float = 0.0
    state: str = ""
    frame_rate_hz: float = 0.0
    interlock: str = ""


class Observer(Protocol):
    def on_start(self, info: dict[str, Any]) -> None: ...
    def on_frame(self, snap: Snapshot) -> None: ...
    def on_end(self, summary: dict[str, Any]) -> None: ...


@dataclass(frozen=True)
class RunResult:
    status: str
    reason: str
    run_dir: Path
    summary: dict[str, Any]


def complete_sim_url(url: str, loaded: LoadedRecipe) -> str:
    """Fill a simulated rig's ``wires`` (from the recipe's presets) and ``ambient``
    when the URL does not give them, so ``--port sim://`` simulates what the recipe
    describes."""
    parts = urlsplit(url)
    if parts.scheme not in SIM_SCHEMES:
        return url
    query = dict(parse_qsl(parts.query, keep_blank_values=True))
    rig = loaded.recipe.rig
    if "wires" not in query:
        presets = [w.preset or w.name for w in rig.wires]
        query["wires"] = ",".join(presets)
    if "ambient" not in query and rig.ambient_c is not None:
        query["ambient"] = f"{rig.ambient_c:g}"
    return f"{parts.scheme}://{parts.netloc}{parts.path}?{urlencode(query, safe=',:/')}"


class StopFlag:
    """Set from a signal handler or another thread to stop the run gracefully."""

    def __init__(self) -> None:
        self._ev = threading.Event()
        self.reason = ""

    def set(self, reason: str = "stopped by the operator") -> None:
        self.reason = reason
        self._ev.set()

    def is_set(self) -> bool:
        return self._ev.is_set()


class Runner:
    """Runs one experiment on one port.

    Parameters
    ----------
    loaded : LoadedRecipe
    port_url : str
        Any pyserial URL: ``/dev/ttyACM0``, ``sim://...``, ``avrsim://...``.
    run_dir : Path
    duration_s : float or None
        Overrides the recipe's ``duration_s``.
    observer : Observer or None
        Live view (status, plot); called from the loop thread, must not block.
    stop : StopFlag or None
    signals : RunSignals or None
        Installed signal handlers to coordinate with (the CLI's); None: the
        runner installs quiet ones on the main thread.
    allow_no_watchdog : bool
        Drive a board without a watchdog (also ``rig.allow_no_watchdog``).
    open_link : callable or None
        ``open_link(url, protocol, n_wires) -> link``; defaults to
        :func:`smarig.transport.open_link` (tests inject fakes).
    command_line : list of str or None
        The command recorded in run.yaml (default ``sys.argv``).
    timing : bool
        Keep each frame's processing time in :attr:`frame_times` (``smarig bench``).
    """

    def __init__(
        self,
        loaded: LoadedRecipe,
        port_url: str,
        run_dir: str | Path,
        duration_s: float | None = None,
        observer: Observer | None = None,
        stop: StopFlag | None = None,
        open_link: Callable[..., Any] | None = None,
        command_line: list[str] | None = None,
        timing: bool = False,
        signals: RunSignals | None = None,
        allow_no_watchdog: bool = False,
    ) -> None:
        self.loaded = loaded
        self.recipe = loaded.recipe
        self.port_url = complete_sim_url(port_url, loaded)
        self.run_dir = Path(run_dir)
        self.duration_s = duration_s if duration_s is not None else self.recipe.duration_s
        self.observer = observer
        self.stop = stop or StopFlag()
        self._open_link = open_link
        self.command_line = command_line if command_line is not None else sys.argv
        self.wires = self.recipe.wire_names()
        self.n = len(self.wires)
        #: The per-frame signal path (taps -> ... -> duties -> row); the loop around it
        #: polls, sends, writes and observes.
        self.processor = FrameProcessor.from_recipe(loaded, duration_s=self.duration_s)
        self.cal = self.processor.cal
        self.filters = self.processor.filters
        self.controller = self.processor.controller
        interlocks, heat = self.processor.interlocks, self.processor.heat
        assert interlocks is not None and heat is not None
        self.interlocks: Interlocks = interlocks
        self.heat: HeatSupervisor = heat
        self.signals = signals
        self.allow_no_watchdog = allow_no_watchdog or self.recipe.rig.allow_no_watchdog
        self.no_watchdog = False
        self.writer: RunWriter | None = None
        self.degraded: dict[str, str] = {}
        self.watchdog_trips = 0
        self.snapshot = Snapshot(duration_s=self.duration_s, wires=list(self.wires))
        self.hello: Hello | None = None
        self.link: Any = None
        #: Host processing time of each frame, s (decoded frame -> command sent and
        #: row written), kept only with ``timing=True`` (for ``smarig bench``).
        self.frame_times: list[float] | None = [] if timing else None

    # ------------------------------------------------------------------ setup

    def _connect(self) -> None:
        if self._open_link is None:
            from smarig.transport import open_link

            self._open_link = open_link
        rig = self.recipe.rig
        self.link = self._open_link(self.port_url, protocol=rig.protocol, n_wires=self.n)
        configure = getattr(self.link, "configure_host", None)
        if callable(configure):  # the legacy sketch is paced by the link; the channel map
            configure(rig.sample_rate_hz, None if rig.channels is None else tuple(rig.channels))
        hello = self.link.hello(timeout_s=2.0, abort=self.stop.is_set)
        self.hello = hello
        if self.stop.is_set():
            raise _Stopped(self.stop.reason)
        if hello is not None:
            self.n_dev = hello.n_wires  # _safe_stop's D command must match the device
        if hello is None:
            raise DeviceError(
                f"{self.port_url}: no hello reply and no frames: is this a smarig rig "
                "(firmware flashed, right port, 115200 baud)?"
            )
        if not hello.legacy and hello.protocol_version != PROTOCOL_VERSION:
            raise DeviceError(
                f"{self.port_url}: firmware {hello.firmware} {hello.firmware_version} speaks "
                f"protocol {hello.protocol_version}, this smarig {__version__} speaks "
                f"{PROTOCOL_VERSION}: flash firmware/arduino_mega "
                f"(make -C firmware/arduino_mega upload MONITOR_PORT={self.port_url})"
            )
        if hello.n_wires < self.n:
            raise DeviceError(
                f"{self.port_url}: the device has {hello.n_wires} wire channel(s), the recipe "
                f"names {self.n} ({', '.join(self.wires)})"
            )
        if rig.channels is not None and max(rig.channels) >= hello.n_wires:
            raise DeviceError(
                f"{self.port_url}: rig.channels {list(rig.channels)} names channel "
                f"{max(rig.channels)}, the device has channels 0..{hello.n_wires - 1}"
            )
        if hello.legacy or hello.watchdog_ms <= 0:
            if not self.allow_no_watchdog:
                raise DeviceError(
                    f"{self.port_url}: the board runs {hello.firmware or 'a firmware'} without a "
                    "watchdog: if the host crashed the heater would stay on. Flash "
                    "firmware/arduino_mega (make -C firmware/arduino_mega upload), or accept "
                    "the risk explicitly with --allow-no-watchdog (rig.allow_no_watchdog: true)"
                )
            self.no_watchdog = True
            log.warning("%s: %s", self.port_url, NO_WATCHDOG_WARNING)
        if not hello.legacy:
            if hello.rate_hz != rig.sample_rate_hz:
                self.link.send(SetRate(rig.sample_rate_hz))
            if hello.watchdog_ms != rig.watchdog_ms:
                self.link.send(SetWatchdog(rig.watchdog_ms))
            if hello.pulse != rig.pulse:
                self.link.send(SetPulse(rig.pulse))

    def _meta(self, start: str) -> dict[str, Any]:
        h = self.hello
        return {
            "smarig_version": __version__,
            "mode": self.loaded.mode,
            "port": self.port_url,
            "start_time": start,
            "command": list(self.command_line),
            "recipe_file": str(self.loaded.path) if self.loaded.path else None,
            "duration_s": self.duration_s,
            "wires": list(self.wires),
            "protocol": self._protocol_found(),
            "hello": None
            if h is None
            else {
                "firmware": h.firmware,
                "firmware_version": h.firmware_version,
                "protocol_version": h.protocol_version,
                "n_wires": h.n_wires,
                "rate_hz": h.rate_hz,
                "watchdog_ms": h.watchdog_ms,
                "pulse": h.pulse,
                "pulse_us": h.pulse_us,
                "pins": dict(h.pins),
                "legacy": h.legacy,
            },
            "recipe": self.loaded.data,
        }

    def _protocol_found(self) -> str | None:
        """The device kind found on the port: ``smarig``, ``legacy`` or None (nothing)."""
        h = self.hello
        if h is None:
            return None
        return "legacy" if h.legacy else "smarig"

    # ------------------------------------------------------------------ run

    def run(self) -> RunResult:
        """Run the experiment; always ends with the safe stop and a summary.

        Signals (:mod:`smarig.runner.signals`): when no ``signals`` object was
        given and this is the main thread, a quiet :class:`RunSignals` is
        installed for the run, so SIGTERM, SIGHUP, SIGQUIT and Ctrl-C all end
        in the safe stop. The body is wrapped twice: the one
        :class:`KeyboardInterrupt` a second Ctrl-C may raise lands either in the
        inner ``try`` or in the outer one, and both lead to the safe stop, which
        no signal can interrupt (the handlers ignore everything once
        ``safe_stop_begun`` is set).
        """
        own = None
        if self.signals is None and RunSignals.can_install():
            own = self.signals = RunSignals(self.stop, quiet=True)
            own.install()
        try:
            return self._run()
        finally:
            if own is not None:
                own.finished = True
                own.restore(keep=False)
                self.signals = None

    def _begin_safe_stop(self) -> None:
        if self.signals is not None:
            self.signals.safe_stop_begun = True

    def _run(self) -> RunResult:
        start = utc_now()
        t_wall0 = time.monotonic()
        status, reason, interlock = Status.FAILED, "internal error", ""
        self.frames = 0
        self.t_s = 0.0
        try:
            status, reason, interlock = self._body(start)
            self._begin_safe_stop()
        except KeyboardInterrupt:
            self._begin_safe_stop()
            status, reason, interlock = Status.ABORTED, "interrupted (Ctrl-C)", ""
        except BaseException as exc:  # noqa: BLE001 - e.g. the writer could not claim the dir
            self._begin_safe_stop()
            if self.writer is None:
                self._safe_stop()
                raise
            status, reason, interlock = Status.FAILED, f"internal error: {exc}", ""
        zeroed = self._safe_stop()
        writer = self.writer
        if writer is None:  # pragma: no cover - the writer is made first
            raise SmarigError(reason)
        writer.event(self.t_s, "", "safe_stop",
                     "heaters off (S and D 0 sent)" if zeroed
                     else ("no port open" if self.link is None
                           else "could not command the heaters off"))
        writer.sync()  # heaters are off: the record may take the time it needs now
        if writer.error:
            self._degrade("record", f"record incomplete: {writer.error}")
            if status == Status.SUCCESS:
                status, reason = Status.FAILED, f"record incomplete: {writer.error}"
        summary = {
            "status": status,
            "reason": reason or ("completed" if status == Status.SUCCESS else ""),
            "degraded": bool(self.degraded),
            "degraded_reasons": list(self.degraded.values()),
            "interlock": interlock or None,
            "frames": self.frames,
            "bad_frames": self._bad_frames(),
            "duration_s": round(self.t_s, 3),
            "wall_s": round(time.monotonic() - t_wall0, 3),
            "start_time": start.isoformat(),
            "end_time": utc_now().isoformat(),
            "duties_zeroed": zeroed,
            "watchdog_trips": self.watchdog_trips,
            "heat_budget": self.heat.summary(),
            "no_watchdog": self.no_watchdog,
            "run_dir": str(self.run_dir),
            "reader": self._reader_stats(),
        }
        summary = writer.close(summary)
        if self.observer:
            try:
                self.observer.on_end(summary)
            except Exception:  # noqa: BLE001 - a display must not fail a finished run
                log.exception("live view failed at the end of the run")
        return RunResult(status, str(summary["reason"]), self.run_dir, summary)

    def _body(self, start: Any) -> tuple[str, str, str]:
        """Connect and loop; every exception becomes a status (the caller stops safely)."""
        self.extra_columns = self.processor.extra_columns
        self.writer = RunWriter(self.run_dir, self.wires, extra=self.extra_columns)
        writer = self.writer
        try:
            try:
                self._connect()
            finally:
                writer.write_meta(self._meta(start.isoformat()))
            self._announce()
            status, reason = self._loop()
            return status, reason, ""
        except KeyboardInterrupt:
            return Status.ABORTED, "interrupted (Ctrl-C)", ""
        except _Stopped as exc:
            return Status.ABORTED, str(exc), ""
        except InterlockTripped as exc:
            interlock = str(exc).split(":")[0]
            self.snapshot.interlock = interlock
            writer.event(self.t_s, self._trip_wire(str(exc)), "interlock", str(exc))
            return Status.FAILED, str(exc), interlock
        except SmarigError as exc:
            return Status.FAILED, str(exc), ""
        except Exception as exc:  # noqa: BLE001 - any bug must still stop the heaters
            log.exception("run failed")
            return Status.FAILED, f"internal error: {type(exc).__name__}: {exc}", ""

    def _trip_wire(self, text: str) -> str:
        for w in self.wires:
            if f": {w} " in text:
                return w
        return ""

    def _announce(self) -> None:
        """Events and the live view's start: what protects the wires in this run."""
        writer = self.writer
        assert writer is not None
        for k, lim in enumerate(self.heat.limits):
            w = self.wires[k]
            if lim is None:
                log.warning("heat budget of %s disabled by the recipe", w)
                writer.event(0.0, w, "heat_budget_disabled",
                             "heat_budget.disable is true: no overheat supervision")
            elif lim.max_temp_c > DEFAULT_MAX_TEMP_C:
                log.warning("heat budget of %s raised to %g °C by the recipe", w, lim.max_temp_c)
                writer.event(0.0, w, "heat_budget_raised",
                             f"heat_budget.max_temp_c = {lim.max_temp_c:g} °C (default "
                             f"{DEFAULT_MAX_TEMP_C:g} °C)")
        if self.no_watchdog:
            writer.event(0.0, "", "no_watchdog", NO_WATCHDOG_WARNING)
        if self.observer:
            self._observe("on_start", {
                "run_dir": str(self.run_dir), "port": self.port_url, "mode": self.loaded.mode,
                "wires": self.wires, "duration_s": self.duration_s,
                "protocol": self._protocol_found(), "hello": self.hello,
                "no_watchdog": self.no_watchdog,
                "heat_budget_disabled": [self.wires[k] for k, lim in enumerate(self.heat.limits)
                                         if lim is None],
            })

    def _observe(self, what: str, arg: Any) -> None:
        """Call the live view; a view that fails is dropped, never the run."""
        obs = self.observer
        if obs is None:
            return
        try:
            getattr(obs, what)(arg)
        except Exception as exc:  # noqa: BLE001 - e.g. a closed stdout (`| head`)
            log.warning("live view dropped (%s: %s); the run goes on", type(exc).__name__, exc)
            self.observer = None

    def _degrade(self, kind: str, text: str) -> None:
        if self.degraded.get(kind) != text:
            self.degraded[kind] = text

    def _bad_frames(self) -> int:
        st = getattr(self.link, "stats", None)
        return int(getattr(st, "bad_lines", 0)) if st is not None else 0

    def _reader_stats(self) -> dict[str, Any]:
        st = getattr(self.link, "stats", None)
        if st is None:
            return {}
        return {
            "lines": st.lines,
            "bad_lines": st.bad_lines,
            "bad_reasons": dict(st.bad_reasons),
            "missed_frames": st.missed_frames,
            "resets": st.resets,
        }

    def _safe_stop(self) -> bool:
        """Command every duty to 0 (twice: S and D 0), then close. Never raises.

        Called with the signal handlers in "safe stop" mode (nothing raises in
        here from a signal); each write is bounded by the port's write timeout.
        """
        self._begin_safe_stop()
        link, ok = self.link, False
        if link is None:
            return False
        for cmd in (Stop(), SetDuties((0,) * getattr(self, "n_dev", self.n))):
            try:
                link.send(cmd)
                ok = True
            except BaseException as exc:  # noqa: BLE001 - even a Ctrl-C must not skip D,0
                log.warning("could not command duties 0 on %s: %s", self.port_url, exc)
        if getattr(link, "legacy", None) is True:  # a legacy stop counts once echoed
            ok = bool(getattr(link, "legacy_stop_confirmed", False))
        try:
            link.close()
        except BaseException as exc:  # noqa: BLE001
            log.warning("closing %s: %s", self.port_url, exc)
        return ok

    def _realtime(self) -> bool:
        """Whether the port's device time is paced by the wall clock (a real board)."""
        parts = urlsplit(self.port_url)
        if parts.scheme not in SIM_SCHEMES:
            return True
        q = dict(parse_qsl(parts.query))
        return q.get("realtime", "0") not in ("", "0", "false", "no")

    def _loop(self) -> tuple[str, str]:
        """Poll, hand each new frame to :attr:`processor`, send, write and observe."""
        link = self.link
        n, n_dev = self.n, self.n_dev
        processor = self.processor
        interlocks = self.interlocks
        writer = self.writer
        assert writer is not None
        duration = self.duration_s
        rig = self.recipe.rig
        silence = self.recipe.interlocks.silence_timeout_s
        legacy = bool(self.hello and self.hello.legacy)
        realtime = self._realtime()
        clock = DeviceClock(self.port_url, realtime=realtime, check_steps=not legacy)
        period_s = 1.0 / rig.sample_rate_hz
        # a host stall: longer than this between two loop passes lets the device
        # watchdog zero the heaters (read timeout 0.25 s + margin)
        stall_s = rig.watchdog_ms / 1000.0 + 0.35
        # silence is judged on the link's clock: the board's own on sim:// and avrsim://
        # (a slow simulation is not a silent board), the wall clock on a real port
        link_clock = getattr(link, "clock", None)
        if not callable(link_clock):
            link_clock = time.monotonic
        last_frame_wall = link_clock()
        prev_pass = time.monotonic()
        pad = (0,) * (n_dev - n)
        self._wd_prev = False
        self._n_events = 0
        self._rate = (time.monotonic(), 0)
        times = self.frame_times
        perf = time.perf_counter
        t_prev: float | None = None
        gaps, gap_max, skipped = 0, 0.0, 0
        stalls, stall_max = 0, 0.0
        reader_stats = getattr(link, "stats", None)
        if not hasattr(reader_stats, "bad_lines"):
            reader_stats = None
        while True:
            if self.stop.is_set():
                return Status.ABORTED, self.stop.reason
            if writer.error:
                raise SmarigError(f"{self.run_dir}: cannot record: {writer.error}")
            items = link.poll()
            now = time.monotonic()
            # (in virtual time the device waits for the host: a pause is no stall)
            if realtime and now - prev_pass > stall_s:
                stalls += 1
                stall_max = max(stall_max, now - prev_pass)
                log.warning("host stalled %.2f s between two frames", now - prev_pass)
                self._degrade("stall", f"host stalled {stalls} time(s), longest "
                              f"{stall_max:.2f} s (the device watchdog is {rig.watchdog_ms} ms)")
            prev_pass = now
            if not items and reader_stats is not None:  # lines that make no frame still count
                interlocks.check_lines(reader_stats.lines, reader_stats.bad_lines)
            # the silence interlock counts frames with advancing device time, not bytes
            quiet = link_clock() - last_frame_wall
            if quiet > silence:
                raise TransportError(
                    f"{self.port_url}: no frames for {quiet:.1f} s "
                    f"(interlocks.silence_timeout_s = {silence:g}): device stopped sending; "
                    "check the USB cable and that the board is powered"
                )
            for item in items:
                if not isinstance(item, Frame):
                    self._not_a_frame(item)
                    continue
                frame = item
                tp0 = perf()
                if frame.n_wires < n:
                    skipped += 1
                    log.warning("frame with %d wires, expected %d: skipped", frame.n_wires, n)
                    self._degrade("skipped", f"{skipped} frame(s) with too few wires skipped")
                    continue
                t_s = clock.update(frame.seq, frame.t_ms, now)
                if not clock.advanced and t_prev is not None:
                    continue  # a repeated sample: no new time, nothing to control
                last_frame_wall = link_clock()
                if t_prev is not None and t_s - t_prev > 1.5 * period_s:
                    gaps += 1
                    gap_max = max(gap_max, t_s - t_prev)
                    self._degrade("frame_gap", f"{gaps} gap(s) in the frames, longest "
                                  f"{gap_max:.3f} s (sample period {period_s:.3f} s)")
                t_prev = t_s
                self.t_s = t_s
                self._watchdog(frame, t_s)
                step = processor.step(frame, t_s)
                if reader_stats is not None:
                    interlocks.check_lines(reader_stats.lines, reader_stats.bad_lines)
                link.send(SetDuties(step.duties + pad))
                writer.row(step.row)
                self.frames += 1
                self._controller_events()
                if self.observer is not None:
                    self._observe_frame(step, now)
                if times is not None:
                    times.append(perf() - tp0)
                if t_s >= duration:
                    return Status.SUCCESS, f"completed {duration:g} s"
                if step.output.done:
                    return self._controller_end(step.output)

    def _not_a_frame(self, item: Any) -> None:
        """A board reset ends the run; a rejected command is logged; other items are ignored."""
        if isinstance(item, ResetEvent):
            raise DeviceError(
                f"{self.port_url}: board reset mid-run ({item.reason}; seq "
                f"{item.last_seq} -> {item.seq}): heaters were off during the reset; "
                "check the supply and the USB cable, then start a new run"
            )
        if isinstance(item, DeviceReportedError):
            log.warning("device rejected a command: %s", item)

    def _watchdog(self, frame: Frame, t_s: float) -> None:
        """Count and record the device watchdog's trips (rising edges of its flag)."""
        wd = bool(frame.flags & Flags.WATCHDOG)
        # a flag already set on the first frame is the board's power-up timeout
        # (no host yet), not a trip of this run
        if wd and not self._wd_prev and self.frames > 0:
            self.watchdog_trips += 1
            log.warning("device watchdog tripped: the host did not answer in time")
            assert self.writer is not None
            self.writer.event(t_s, "", "watchdog",
                              f"device zeroed the duties (trip {self.watchdog_trips})")
            self._degrade("watchdog", f"device watchdog zeroed the heaters "
                          f"{self.watchdog_trips} time(s)")
        self._wd_prev = wd

    def _controller_events(self) -> None:
        """Write the controller's events that came since the last frame."""
        evs = self.controller.events()
        if len(evs) > self._n_events:
            assert self.writer is not None
            for ev in evs[self._n_events:]:
                w = ev.get("wire")
                wname = self.wires[w] if isinstance(w, int) else str(w or "")
                self.writer.event(ev["t_s"], wname, ev["kind"], str(ev.get("detail", "")))
            self._n_events = len(evs)

    def _observe_frame(self, step: Step, now: float) -> None:
        """Refresh the snapshot and hand it to the live view."""
        snap = self.snapshot
        t0, count = self._rate
        count += 1
        if now - t0 >= 1.0:
            snap.frame_rate_hz = count / (now - t0)
            t0, count = now, 0
        self._rate = (t0, count)
        out, sample = step.output, step.sample
        snap.t_s = sample.t_s
        snap.frames = self.frames
        snap.bad_frames = self._bad_frames()
        snap.states = out.states
        snap.r_ohm = sample.r_ohm
        snap.r_ref_ohm = out.r_ref_ohm or (None,) * self.n
        snap.duties = step.duties
        snap.disp_mm = sample.disp_mm
        snap.ref_mm = out.ref_mm
        snap.force_n = sample.force_n
        snap.state = out.state
        self._observe("on_frame", snap)

    def _controller_end(self, out: Output) -> tuple[str, str]:
        """The status of a run the controller ended."""
        if out.state in FAILED_STATES:
            cuts = [e for e in self.controller.events() if e.get("kind") == "cut"]
            why = str(cuts[-1].get("detail", "")) if cuts else ""
            return Status.FAILED, f"controller cut the heating ({out.state}): {why}".rstrip(": ")
        return Status.SUCCESS, f"controller finished ({out.state})"
