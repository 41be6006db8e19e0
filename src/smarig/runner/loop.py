"""The run loop: frame in -> derived signals -> controller -> command out -> record.

Every exit path (normal end, Ctrl-C, SIGTERM, exception, port loss, interlock)
commands every duty to 0 before the port closes, and the run ends with a
status ``success``, ``aborted`` or ``failed`` and a reason in summary.json.
"""

from __future__ import annotations

import logging
import math
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol
from urllib.parse import parse_qsl, urlencode, urlsplit

from smarig import __version__
from smarig.control import Output, Sample, duty_to_volts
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
from smarig.runner.interlocks import Interlocks
from smarig.runner.modes import build_controller
from smarig.signal import Calibration, StreamingButter, WireCalibration
from smarig.types import Flags, Frame, Hello

log = logging.getLogger(__name__)

SIM_SCHEMES = ("sim", "avrsim")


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
    open_link : callable or None
        ``open_link(url, protocol, n_wires) -> link``; defaults to
        :func:`smarig.transport.open_link` (tests inject fakes).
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
        rc = self.recipe.calibration
        self.cal = Calibration(
            wires=tuple(WireCalibration(w.name, w.r_shunt_ohm) for w in self.recipe.rig.wires),
            vref_v=rc.vref_v,
            adc_max=rc.adc_max,
            disp_mm_per_v=rc.disp_mm_per_v,
            load_n_per_v=rc.load_n_per_v,
            load_zero_v=rc.load_zero_v,
        )
        f = self.recipe.filter
        fs = float(self.recipe.rig.sample_rate_hz)
        self.filters = [StreamingButter(f.order, f.cutoff_hz, fs) for _ in self.wires]
        self.controller = build_controller(loaded)
        self.interlocks = Interlocks(self.recipe.interlocks, self.wires)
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
        start = utc_now()
        t_wall0 = time.monotonic()
        writer = RunWriter(self.run_dir, self.wires)
        self.writer = writer
        status, reason, interlock = Status.SUCCESS, "", ""
        self.frames = 0
        self.t_s = 0.0
        try:
            try:
                self._connect()
            finally:
                writer.write_meta(self._meta(start.isoformat()))
            if self.observer:
                self.observer.on_start({"run_dir": str(self.run_dir), "port": self.port_url,
                                        "mode": self.loaded.mode, "wires": self.wires,
                                        "protocol": self._protocol_found(),
                                        "hello": self.hello,
                                        "duration_s": self.duration_s})
            status, reason = self._loop()
        except KeyboardInterrupt:
            status, reason = Status.ABORTED, "interrupted (Ctrl-C)"
        except _Stopped as exc:
            status, reason = Status.ABORTED, str(exc)
        except InterlockTripped as exc:
            status, reason, interlock = Status.FAILED, str(exc), str(exc).split(":")[0]
            self.snapshot.interlock = interlock
            writer.event(self.t_s, "", "interlock", str(exc))
        except SmarigError as exc:
            status, reason = Status.FAILED, str(exc)
        except Exception as exc:  # noqa: BLE001 - any bug must still stop the heaters
            log.exception("run failed")
            status, reason = Status.FAILED, f"internal error: {type(exc).__name__}: {exc}"
        finally:
            zeroed = self._safe_stop()
        summary = {
            "status": status,
            "reason": reason or ("completed" if status == Status.SUCCESS else ""),
            "interlock": interlock or None,
            "frames": self.frames,
            "bad_frames": self._bad_frames(),
            "duration_s": round(self.t_s, 3),
            "wall_s": round(time.monotonic() - t_wall0, 3),
            "start_time": start.isoformat(),
            "end_time": utc_now().isoformat(),
            "duties_zeroed": zeroed,
            "run_dir": str(self.run_dir),
            "reader": self._reader_stats(),
        }
        writer.close(summary)
        if self.observer:
            self.observer.on_end(summary)
        return RunResult(status, str(summary["reason"]), self.run_dir, summary)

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
        """Command every duty to 0 (twice: S and D 0), then close. Never raises."""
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

    def _loop(self) -> tuple[str, str]:
        link = self.link
        n, n_dev = self.n, self.n_dev
        cal = self.cal
        vscale = cal.vref_v / cal.adc_max
        shunts = [w.r_shunt_ohm for w in cal.wires]
        filters = self.filters
        controller = self.controller
        interlocks = self.interlocks
        writer = self.writer
        snap = self.snapshot
        observer = self.observer
        duration = self.duration_s
        silence = self.recipe.interlocks.silence_timeout_s
        resistance = Calibration.resistance
        zero_v: float | None = None
        t0_ms: int | None = None
        watchdog_seen = False
        frame_prev_cmd: tuple[int, ...] = (0,) * n
        # silence is judged on the link's clock: the board's own on sim:// and avrsim://
        # (a slow simulation is not a silent board), the wall clock on a real port
        clock = getattr(link, "clock", None)
        if not callable(clock):
            clock = time.monotonic
        last_frame_wall = clock()
        pad = (0,) * (n_dev - n)
        last_cmd: tuple[int, ...] = (0,) * n
        n_events = 0
        rate_t0, rate_n = time.monotonic(), 0
        times = self.frame_times
        perf = time.perf_counter
        reader_stats = getattr(link, "stats", None)
        if not hasattr(reader_stats, "bad_lines"):
            reader_stats = None
        while True:
            if self.stop.is_set():
                return Status.ABORTED, self.stop.reason
            items = link.poll()
            now = time.monotonic()
            if not items:
                if reader_stats is not None:  # lines that make no frame still count
                    interlocks.check_lines(reader_stats.lines, reader_stats.bad_lines)
                quiet = clock() - last_frame_wall
                if quiet > silence:
                    raise TransportError(
                        f"{self.port_url}: no frames for {quiet:.1f} s "
                        f"(interlocks.silence_timeout_s = {silence:g}): device stopped sending; "
                        "check the USB cable and that the board is powered"
                    )
                continue
            for item in items:
                if not isinstance(item, Frame):
                    if isinstance(item, ResetEvent):
                        raise DeviceError(
                            f"{self.port_url}: board reset mid-run ({item.reason}; seq "
                            f"{item.last_seq} -> {item.seq}): heaters were off during the reset; "
                            "check the supply and the USB cable, then start a new run"
                        )
                    if isinstance(item, DeviceReportedError):
                        log.warning("device rejected a command: %s", item)
                    continue
                frame = item
                tp0 = perf()
                if frame.n_wires < n:
                    log.warning("frame with %d wires, expected %d: skipped", frame.n_wires, n)
                    continue
                last_frame_wall = clock()
                if t0_ms is None:
                    t0_ms = frame.t_ms
                    zero_v = frame.disp * vscale
                t_s = (frame.t_ms - t0_ms) / 1000.0
                self.t_s = t_s
                row: list[Any] = [t_s, frame.seq, frame.t_ms, int(frame.flags)]
                r_f = []
                r_r = []
                for k in range(n):
                    c1, c2, c3 = frame.taps[k]
                    v1, v2, v3 = c1 * vscale, c2 * vscale, c3 * vscale
                    r = resistance(v1, v2, v3, shunts[k])
                    rf = filters[k](r)
                    r_r.append(r)
                    r_f.append(rf)
                disp_mm = (frame.disp * vscale - zero_v) * cal.disp_mm_per_v  # type: ignore[operator]
                force = (frame.load * vscale - cal.load_zero_v) * cal.load_n_per_v
                sample = Sample(t_s, tuple(r_f), tuple(r_r), disp_mm, force, frame.duties[:n])
                out: Output = controller.update(sample)
                duties = tuple(max(0, min(255, int(d))) for d in out.duties)
                if t_s >= duration or out.done:
                    duties = (0,) * n
                interlocks.check(t_s, duties, sample.r_ohm, bool(frame.flags & Flags.PULSE),
                                 sample.r_raw_ohm)
                if reader_stats is not None:
                    interlocks.check_lines(reader_stats.lines, reader_stats.bad_lines)
                link.send(SetDuties(duties + pad))
                frame_prev_cmd = last_cmd
                last_cmd = duties
                refs = out.r_ref_ohm or (None,) * n
                for k in range(n):
                    c1, c2, c3 = frame.taps[k]
                    d = frame.duties[k]
                    row += [
                        c1, c2, c3, c1 * vscale, c2 * vscale, c3 * vscale,
                        r_r[k], r_f[k], d, duties[k], duty_to_volts(d),
                        out.states[k] if k < len(out.states) else "", refs[k],
                    ]  # fmt: skip
                row += [frame.disp, disp_mm, frame.load, force, out.ref_mm, out.state]
                writer.row(row)
                self.frames += 1
                evs = controller.events()
                if len(evs) > n_events:
                    for ev in evs[n_events:]:
                        w = ev.get("wire")
                        wname = self.wires[w] if isinstance(w, int) else str(w or "")
                        writer.event(ev["t_s"], wname, ev["kind"], str(ev.get("detail", "")))
                    n_events = len(evs)
                if observer is not None:
                    rate_n += 1
                    if now - rate_t0 >= 1.0:
                        snap.frame_rate_hz = rate_n / (now - rate_t0)
                        rate_t0, rate_n = now, 0
                    snap.t_s = t_s
                    snap.frames = self.frames
                    snap.bad_frames = self._bad_frames()
                    snap.states = out.states
                    snap.r_ohm = sample.r_ohm
                    snap.r_ref_ohm = refs
                    snap.duties = last_cmd
                    snap.disp_mm = disp_mm
                    snap.ref_mm = out.ref_mm
                    snap.force_n = force
                    snap.state = out.state
                    observer.on_frame(snap)
                if frame.flags & Flags.WATCHDOG and any(frame_prev_cmd) and not watchdog_seen:
                    watchdog_seen = True
                    log.warning("device watchdog tripped: the host did not answer in time")
                    writer.event(t_s, "", "watchdog", "device zeroed the duties")
                if times is not None:
                    times.append(perf() - tp0)
                if t_s >= duration:
                    return Status.SUCCESS, f"completed {duration:g} s"
                if out.done:
                    if out.state in FAILED_STATES:
                        cuts = [e for e in controller.events() if e.get("kind") == "cut"]
                        why = str(cuts[-1].get("detail", "")) if cuts else ""
                        return Status.FAILED, f"controller cut the heating ({out.state}): {why}".rstrip(": ")
                    return Status.SUCCESS, f"controller finished ({out.state})"
                if math.isnan(t_s):  # pragma: no cover - defensive
                    raise DeviceError("device clock is not a number")
