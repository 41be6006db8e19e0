"""Open serial ports by URL and talk protocol v1 over them (the only importer of ``serial``).

Importing this module registers :mod:`smarig.sim` with pyserial, so
every URL pyserial knows works, plus ``sim://`` (and ``avrsim://``)::

    from smarig.transport import open_link
    link = open_link("sim://?wires=sma1,sma2&seed=1", protocol="auto")
    hello = link.hello(timeout_s=2.0)
    while True:
        for item in link.poll():          # Frame, Hello, Ack, DeviceReportedError, ResetEvent
            ...
            link.send(SetDuties((255, 0)))

Errors: every pyserial or OS error becomes :class:`~smarig.errors.TransportError`
with a one-line cause and fix (no such port, permission denied, port busy,
port vanished).
"""

from __future__ import annotations

import errno
import logging
import math
import re
import time
from collections.abc import Callable
from typing import Any

import serial

from smarig.errors import SmarigError, TransportError
from smarig.protocol import (
    Command,
    FrameReader,
    HelloRequest,
    Item,
    ProtocolMode,
    ReaderStats,
    SetDuties,
    Stop,
    format_command,
    format_legacy_command,
)
from smarig.protocol.legacy import LEGACY_CHANNELS
from smarig.types import Frame, Hello

__all__ = ["DEFAULT_TIMEOUT_S", "Link", "open_link", "open_port"]

log = logging.getLogger(__name__)

if "smarig.sim" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("smarig.sim")

DEFAULT_TIMEOUT_S = 0.25  # read timeout: how long one poll() may block on a silent port
#: Write timeout: a port that stops accepting bytes (a stalled USB adapter, a board
#: that stopped reading) fails the write after this long instead of blocking the
#: host forever; the safe stop's two writes take at most twice this.
WRITE_TIMEOUT_S = 0.5
HELLO_RETRY_S = 0.5  # resend H this often (the Mega's bootloader eats the first one after a reset)
HELLO_RETRY_FRAMES = 10  # ... or after this many frames without a reply (virtual time)
LEGACY_PROBE_S = 0.15  # silence after which detection sends the legacy-safe 0,0,0 again
LEGACY_RESEND_PERIODS = 3  # re-send the last command after this many periods of silence
LEGACY_LOST_LINES = 3  # a command not echoed within this many lines counts as lost
AUTO_FALLBACK_S = (
    1.5  # auto, silent board, probes unanswered this long: not a legacy sketch, send H
)
LEGACY_MAX_COMMAND = 60  # bytes: the sketch's serial receive buffer holds 64
LEGACY_STOP_S = 1.5  # how long the safe stop waits for the sketch to echo 0,0,0 (device time)
LEGACY_STOP_WALL_S = 30.0  # ... and at most this long by the wall clock (a slow simulator)
HELLO_WALL_FACTOR = 10  # hello: simulated boards get timeout_s of their own clock, up to 10x wall
_PORT_HINT = "run `smarig ports` to list the serial ports"


def _errno_of(exc: BaseException) -> int | None:
    for e in (exc, exc.__cause__, exc.__context__):
        if isinstance(e, OSError) and e.errno:
            return e.errno
    m = re.search(r"\[Errno (\d+)\]", str(exc))
    return int(m.group(1)) if m else None


def explain_open(url: str, exc: BaseException) -> str:
    """One line: what failed opening ``url`` and what to do about it."""
    cause = exc.__cause__
    if isinstance(cause, SmarigError):
        return str(cause)
    text = str(exc)
    if isinstance(exc, ValueError) and "protocol" in text and "not known" in text:
        return (
            f"{url}: unknown URL scheme ({text}); expected a device path such as /dev/ttyACM0 "
            "or /dev/serial/by-id/..., or sim://, avrsim://, loop://, socket://"
        )
    code = _errno_of(exc)
    if code == errno.ENOENT or "No such file" in text:
        return f"{url}: no such port; check the USB cable and the path, or {_PORT_HINT}"
    if code == errno.EACCES or "Permission denied" in text:
        return (
            f"{url}: permission denied; add your user to the dialout group "
            "(sudo usermod -aG dialout $USER), then log out and in again"
        )
    if code in (errno.EBUSY, errno.EAGAIN) or "busy" in text.lower() or "lock" in text.lower():
        return (
            f"{url}: port busy; another program has it open (Arduino IDE serial monitor, "
            "another smarig run, ModemManager): close it and retry"
        )
    return f"{url}: cannot open the port: {text}"


def open_port(url: str, baudrate: int = 115200, timeout: float | None = DEFAULT_TIMEOUT_S,
              write_timeout: float | None = WRITE_TIMEOUT_S) -> Any:
    """Open any pyserial URL (device path, ``sim://``, ``avrsim://``, ``loop://``...).

    Parameters
    ----------
    url : str
        Device path or URL.
    baudrate : int, baud
    timeout : float or None, s
        Read timeout (pyserial semantics).
    write_timeout : float or None, s
        Write timeout (pyserial semantics); never None on a run's port.

    Returns
    -------
    serial.SerialBase
        The open port.

    Raises
    ------
    TransportError
        With the cause and the fix in one line.
    """
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=timeout,
                                     write_timeout=write_timeout, exclusive=True)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise TransportError(explain_open(url, exc)) from exc


def open_link(
    url: str,
    protocol: ProtocolMode | str = ProtocolMode.AUTO,
    n_wires: int | None = None,
    baudrate: int = 115200,
    timeout: float | None = DEFAULT_TIMEOUT_S,
) -> Link:
    """Open ``url`` and wrap it in a :class:`Link` speaking ``protocol``."""
    return Link(open_port(url, baudrate=baudrate, timeout=timeout), protocol, n_wires, url=url)


class Link:
    """A port with the protocol on top: commands out, decoded items in.

    Parameters
    ----------
    port : serial.SerialBase
        An open port (:func:`open_port`).
    protocol : ProtocolMode or str
        ``smarig``, ``legacy`` or ``auto`` (detected from the first valid lines).
    n_wires : int or None
        The host's wire count (informational; a legacy device always has 3 channels).
    url : str or None
        For messages; defaults to ``port.port``.

    Attributes
    ----------
    reader : FrameReader
    commands_sent : int
    bytes_sent : int
    rate_hz : int
        The sample rate the host wants (set before :meth:`hello`). A legacy
        sketch has no clock of its own: the link paces it to this rate.
    channels : tuple of int or None
        Device channel of each wire, in the host's wire order (``rig.channels``);
        None: wire k on channel k. Frames are given in wire order and duties
        are sent to the mapped channels, for both protocols.
    legacy_stop_confirmed : bool
        Legacy safe stop: the sketch echoed ``0,0,0`` (duties 0 confirmed).
    """

    def __init__(
        self,
        port: Any,
        protocol: ProtocolMode | str = ProtocolMode.AUTO,
        n_wires: int | None = None,
        url: str | None = None,
    ) -> None:
        self.port = port
        self.url = url or str(getattr(port, "port", "?"))
        self.n_wires = n_wires
        self.reader = FrameReader(protocol)
        self.commands_sent = 0
        self.bytes_sent = 0
        self.rate_hz = 20
        self.channels: tuple[int, ...] | None = None
        self.n_device = 0  # device channels (from the hello), for the duty map
        self._closed = False
        self._write_stuck = False
        # legacy pacing state (docs/protocol.md, "Legacy firmware")
        zeros = format_legacy_command((0,) * LEGACY_CHANNELS)
        self._cmd = zeros  # latest command the host wants
        self._sent: bytes | None = None  # last command written and not yet echoed
        self._sent_t = -math.inf
        self._lines_since_sent = 0
        self._last_line_t = -math.inf
        self._held: Frame | None = None  # latest legacy frame, delivered when due
        self._due = -math.inf
        self._owed = False  # a frame was delivered: the host's next command goes out
        self._write_on_echo = False
        self._confirmed: bytes | None = None  # what the last echo confirmed
        self.legacy_stop_confirmed = False
        self._stop_tried = False
        self.legacy_lines_skipped = 0  # legacy frames read between two paced ones
        #: The sketch prints every pass (the stream reading): each line gets one command,
        #: padded with leading zeros so that the pass lasts one period.
        self.legacy_streaming = False
        self._pass_base_ms = 15.0  # the sketch's pass without command bytes (estimated)
        self._prev_line: tuple[int, int] | None = None  # (millis, echo length) of the last line

    def configure_host(self, rate_hz: int, channels: tuple[int, ...] | None = None) -> None:
        """The host's sample rate (legacy pacing) and wire-to-channel map (before :meth:`hello`)."""
        self.rate_hz = int(rate_hz)
        self.channels = None if channels is None else tuple(int(c) for c in channels)

    @property
    def stats(self) -> ReaderStats:
        """The reader's counters (lines, frames, bad_lines, bad_reasons, resets, missed_frames)."""
        return self.reader.stats

    @property
    def mode(self) -> ProtocolMode:
        """Protocol in use (``AUTO`` until detected)."""
        return self.reader.mode

    @property
    def legacy(self) -> bool:
        """True when the board runs the thesis's sketch (no watchdog, no hello)."""
        return self.reader.mode is ProtocolMode.LEGACY

    def _vanished(self, exc: BaseException) -> TransportError:
        return TransportError(
            f"port {self.url} vanished: {exc}; check the USB cable and the board's power"
        )

    def clock(self) -> float:
        """Seconds: the simulated board's own clock on sim:// and avrsim://, else the wall clock."""
        return self._clock()

    def _clock(self) -> float:
        """Seconds: the simulated board's own clock on sim:// and avrsim://, else the wall clock."""
        t = getattr(self.port, "device_time_s", None)
        return float(t) if isinstance(t, (int, float)) else time.monotonic()

    # ------------------------------------------------------------------ I/O

    def _read(self, timeout: float | None = None) -> bytes:
        port = self.port
        try:
            if timeout is not None:
                saved = port.timeout
                port.timeout = timeout
            try:
                data = port.read(max(1, port.in_waiting))
                if data:
                    more = port.in_waiting
                    if more:
                        data += port.read(more)
            finally:
                if timeout is not None:
                    port.timeout = saved
        except (serial.SerialException, OSError) as exc:
            raise self._vanished(exc) from exc
        return data

    def poll(self) -> list[Item]:
        """Read what the port has (blocking up to its timeout for the first byte); decode it.

        With a legacy sketch, frames come paced to :attr:`rate_hz`: the latest
        frame is held until one period after the previous command, and the
        last command is re-sent when the sketch stays silent.
        """
        if self.reader.mode is ProtocolMode.LEGACY:
            return self._poll_legacy()
        data = self._read()
        if not data:
            return []
        items = self.reader.feed(data)
        if self.channels is not None:
            items = [self._map_frame(i) if type(i) is Frame else i for i in items]
        return items

    def _map_frame(self, f: Frame) -> Frame:
        ch = self.channels
        if ch is None:
            return f
        return Frame(
            f.seq, f.t_ms, f.flags, tuple(f.taps[c] for c in ch), f.disp, f.load,
            tuple(f.duties[c] for c in ch),
        )  # fmt: skip

    def _legacy_feed(self, data: bytes, out: list[Item]) -> None:
        """Decode legacy bytes: hold the newest frame, track the echoes of what was sent."""
        items = self.reader.feed(data)
        now = self._clock()
        for millis, echo in self.reader.legacy.drain_echoes():
            self._last_line_t = now
            self._lines_since_sent += 1
            if not echo and not self.legacy_streaming:
                # a line with no command in its pass: this sketch prints every pass
                log.info("%s: the legacy sketch prints every pass: pacing it with padded "
                         "commands", self.url)
                self.legacy_streaming = True
            prev, self._prev_line = self._prev_line, (millis, len(echo))
            if echo and prev is not None and prev[1] > 0 and 0 < millis - prev[0] < 200:
                # a pass lasts base + 2 ms per command byte read (delay(2) after each)
                base = millis - prev[0] - 2.0 * len(echo)
                self._pass_base_ms += 0.3 * (min(max(base, 5.0), 40.0) - self._pass_base_ms)
            if echo:
                if self._sent is not None and echo != self._sent:
                    log.warning(
                        "legacy sketch echoed %r for the command %r: it took other bytes with it",
                        echo[:40],
                        self._sent,
                    )
                self._confirmed = echo
                self._sent = None
        if self._sent is not None and self._lines_since_sent >= LEGACY_LOST_LINES:
            log.warning(
                "legacy command %r not echoed in %d lines: lost", self._sent, self._lines_since_sent
            )
            self._sent = None
            self._write_on_echo = True
        for item in items:
            if type(item) is Frame:
                if self._held is not None:
                    self.legacy_lines_skipped += 1
                self._held = self._map_frame(item)
            else:
                out.append(item)
        if self._write_on_echo and self._sent is None:
            self._write_legacy(self._cmd)

    def _resend_s(self) -> float:
        return max(LEGACY_RESEND_PERIODS / self.rate_hz, LEGACY_PROBE_S)

    def _poll_legacy(self) -> list[Item]:
        out: list[Item] = []
        base = self.port.timeout
        period = 1.0 / self.rate_hz
        while True:
            now = self._clock()
            if self._held is not None and (self.legacy_streaming or now >= self._due - 1e-4):
                frame, self._held = self._held, None
                self._owed = True
                nxt = self._due + period
                self._due = nxt if nxt > now else now + period  # keep the phase unless late
                out.append(frame)
                return out
            quiet = now - max(self._sent_t, self._last_line_t)
            if quiet >= self._resend_s():
                # silence: the sketch lost the command or waits for one; say it again
                if self._sent is not None:
                    # its line may be what was lost: the next line cannot rebuild true taps
                    self.reader.legacy.lost()
                self._sent = None
                self._write_legacy(self._cmd)
                continue
            wait = self._resend_s() - quiet
            if self._held is not None:
                wait = min(wait, self._due - now)
            if base is not None:
                wait = min(wait, base)
            data = self._read(max(wait, 1e-4))
            if data:
                self._legacy_feed(data, out)
            if out or self._held is None:
                return out  # nothing to pace (the caller's silence interlock keeps counting)

    def _padded(self, cmd: bytes) -> bytes:
        """``cmd`` with leading zeros so that the streaming sketch's pass lasts one period.

        The sketch spends 2 ms per command byte read; a zero in front of a duty
        changes nothing in its value. So one command per line, padded, paces a
        sketch that prints every pass to the recipe's rate (and its measurement
        pulses with it). At most 60 bytes (its receive buffer holds 64).
        """
        n = round((1000.0 / self.rate_hz - self._pass_base_ms) / 2.0)
        n = min(max(n, len(cmd)), LEGACY_MAX_COMMAND)
        return b"0" * (n - len(cmd)) + cmd

    def _write_legacy(self, cmd: bytes, pad: bool = True) -> None:
        if pad and self.legacy_streaming:
            cmd = self._padded(cmd)
        self.write(cmd)
        self._sent = cmd
        self._sent_t = self._clock()
        self._lines_since_sent = 0
        self._write_on_echo = False
        self.commands_sent += 1

    def _device_duties(self, duties: tuple[int, ...], n_dev: int) -> tuple[int, ...]:
        ch = self.channels
        if ch is None:
            return duties
        out = [0] * max(n_dev, max(ch) + 1)
        for k, c in enumerate(ch):
            if k < len(duties):
                out[c] = duties[k]
        return tuple(out)

    def send(self, cmd: Command) -> None:
        """Send one command.

        To a legacy sketch only duties go, as a bare ``a,b,c``, at most one per
        line received and never before the previous one was echoed (two in one
        pass would run together); :class:`Stop` becomes :meth:`legacy_stop`.
        """
        if self.reader.mode is ProtocolMode.LEGACY:
            if isinstance(cmd, Stop):
                self.legacy_stop()
                return
            if not isinstance(cmd, SetDuties):
                log.debug("legacy sketch has no %s command: not sent", type(cmd).__name__)
                return
            d = self._device_duties(tuple(cmd.duties), LEGACY_CHANNELS)[:LEGACY_CHANNELS]
            self._cmd = format_legacy_command(d)
            if self._stop_tried and not any(d):
                if not self.legacy_stop_confirmed:
                    self.legacy_stop()  # the stop was not echoed yet: try again
                return  # stopped and confirmed: nothing more to say
            self.legacy_stop_confirmed = self._stop_tried = False
            if self._owed:
                self._owed = False
                if self._sent is None:
                    self._write_legacy(self._cmd)
                else:
                    self._write_on_echo = True
            return
        if isinstance(cmd, SetDuties) and self.channels is not None:
            cmd = SetDuties(self._device_duties(tuple(cmd.duties), self.n_device))
        self.write(format_command(cmd))
        self.commands_sent += 1

    def legacy_stop(self) -> bool:
        """Duties 0 on a legacy sketch: a single ``0,0,0``, repeated once per line until echoed.

        Returns True when the sketch echoed exactly ``0,0,0`` (so it applied
        duties 0), False when it did not within 1.5 s (device time). Never sends
        a command before the previous one was echoed or given up as lost.
        """
        zeros = format_legacy_command((0,) * LEGACY_CHANNELS)
        self._cmd = zeros
        self._held = None
        self._write_on_echo = False
        self._stop_tried = True
        start, wall0 = self._clock(), time.monotonic()
        out: list[Item] = []
        pending = False  # our 0,0,0 is written and not yet echoed
        while True:
            now = self._clock()
            if self._sent is None:
                if pending and self._confirmed == zeros:
                    self.legacy_stop_confirmed = True
                    log.info("%s: the legacy sketch echoed 0,0,0: duties 0 confirmed", self.url)
                    return True
                if pending:
                    log.warning(
                        "%s: legacy sketch echoed %r for 0,0,0: sending it again",
                        self.url,
                        (self._confirmed or b"")[:40],
                    )
                self._confirmed = None
                self._write_legacy(zeros, pad=False)
                pending = True
            elif now - self._sent_t >= self._resend_s():
                self._sent = None  # not echoed: lost, say it again
                continue
            if now - start > LEGACY_STOP_S or time.monotonic() - wall0 > LEGACY_STOP_WALL_S:
                log.warning(
                    "%s: the legacy sketch did not echo 0,0,0 within %.1f s",
                    self.url,
                    LEGACY_STOP_S,
                )
                return False
            data = self._read(0.02)
            if data:
                self._legacy_feed(data, out)
                self._write_on_echo = False
                self._held = None

    def write(self, data: bytes) -> None:
        """Write raw bytes (tests use it to send malformed lines)."""
        try:
            self.port.write(data)
        except serial.SerialTimeoutException as exc:
            self._write_stuck = True
            wt = getattr(self.port, "write_timeout", None)
            raise TransportError(
                f"port {self.url} stopped accepting data (a write timed out after "
                f"{wt if wt is not None else '?'} s): the board or the USB adapter hangs; the "
                "board's watchdog zeroes the heaters once commands stop: check the rig, "
                "replug the USB cable"
            ) from exc
        except (serial.SerialException, OSError) as exc:
            raise self._vanished(exc) from exc
        self.bytes_sent += len(data)

    def hello(
        self, timeout_s: float = 2.0, abort: Callable[[], bool] | None = None
    ) -> Hello | None:
        """Ask for the hello line; for the legacy sketch, synthesise one from its lines.

        With ``protocol="smarig"`` it sends ``H`` (again every 0.5 s or 10
        frames). With ``auto`` it first listens, and on silence sends only
        ``0,0,0``, which the legacy sketch takes as duties 0 (``H`` would be
        read as a duty): the smarig firmware streams frames from power-up, so
        its first frame decides; a legacy sketch answers ``0,0,0`` (or prints
        anyway). ``H`` goes once the smarig firmware is recognised, or when the
        board stayed silent through 1.5 s of probes (a running sketch would have
        answered). Items read meanwhile are dropped (counted in :attr:`stats`).

        Returns
        -------
        Hello or None
            None when neither a hello nor a legacy frame came within ``timeout_s``
            (the board's own clock on sim:// and avrsim://, else the wall clock).
        """
        wall_deadline = time.monotonic() + timeout_s * (
            HELLO_WALL_FACTOR if hasattr(self.port, "device_time_s") else 1
        )
        next_h = 0.0
        frames_since_h = 0
        probe_t = t_start = self._clock()  # listen first: a streaming board speaks for itself
        probed = False
        ask_h = False
        zeros = format_legacy_command((0,) * LEGACY_CHANNELS)
        while True:
            now = time.monotonic()
            mode = self.reader.mode
            if (
                mode is ProtocolMode.AUTO
                and not ask_h
                and self.reader.stats.lines == 0
                and self._clock() - t_start >= AUTO_FALLBACK_S
            ):
                # a running legacy sketch answers 0,0,0 at once: this board waits for H
                log.info("%s: silent and no answer to 0,0,0: asking for the hello", self.url)
                ask_h = True
            if (mode is ProtocolMode.SMARIG or ask_h) and (
                now >= next_h or frames_since_h >= HELLO_RETRY_FRAMES
            ):
                if probed:
                    self.write(b"\n")  # end the 0,0,0 probe: the firmware rejects that line
                    probed = False
                self.send(HelloRequest())
                next_h = now + HELLO_RETRY_S
                frames_since_h = 0
            elif mode is not ProtocolMode.SMARIG and not ask_h:
                t = self._clock()
                if t - max(probe_t, self._last_line_t) >= LEGACY_PROBE_S:
                    self.write(zeros)  # the only byte string safe for both boards
                    self._sent, self._sent_t, self._lines_since_sent = zeros, t, 0
                    probe_t = t
                    probed = True
            data = self._read(None if mode is ProtocolMode.SMARIG or ask_h else LEGACY_PROBE_S)
            items: list[Item] = []
            if data:
                self._last_line_t = self._clock() if b"\n" in data else self._last_line_t
                if self.reader.mode is ProtocolMode.LEGACY:
                    self._legacy_feed(data, items)
                else:
                    items = self.reader.feed(data)
                    if self.reader.mode is ProtocolMode.LEGACY:  # detected by this chunk
                        self._legacy_feed(b"", items)
            for item in items:
                if isinstance(item, Hello):
                    log.info("hello from %s: %s", self.url, item)
                    self.n_device = item.n_wires
                    return item
                if isinstance(item, Frame):
                    frames_since_h += 1
            if self.reader.mode is ProtocolMode.LEGACY and (
                self._held is not None or self.reader.legacy.baselines > 0
            ):
                self._held = None
                return self._legacy_hello()
            if abort is not None and abort():
                return None
            if self._clock() - t_start >= timeout_s or time.monotonic() >= wall_deadline:
                log.warning("no hello from %s within %.1f s", self.url, timeout_s)
                return None

    def _legacy_hello(self) -> Hello:
        hello = Hello(
            firmware="thesis-sketch",
            firmware_version="legacy",
            protocol_version=0,
            n_wires=LEGACY_CHANNELS,
            rate_hz=self.rate_hz,
            watchdog_ms=0,
            pulse=True,
            pulse_us=0,
            pins={"pwm": "3,4,5", "taps": "A[i],A[i+3],A[i+6]", "disp": "A15", "load": "A11"},
            legacy=True,
        )
        self.n_device = LEGACY_CHANNELS
        log.warning(
            "%s runs the thesis's legacy sketch: no hello, no watchdog (if the host stops, "
            "the heaters stay as last commanded); smarig paces it to %d Hz",
            self.url,
            self.rate_hz,
        )
        return hello

    def close(self) -> None:
        """Close the port (errors while closing a vanished port are logged, not raised)."""
        if self._closed:
            return
        self._closed = True
        if self._write_stuck:  # drop what is stuck in the output queue: close must not wait on it
            try:
                self.port.reset_output_buffer()
            except (serial.SerialException, OSError, AttributeError) as exc:
                log.debug("flushing %s: %s", self.url, exc)
        try:
            self.port.close()
        except (serial.SerialException, OSError) as exc:
            log.warning("closing %s: %s", self.url, exc)

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
