"""Open serial ports by URL and talk protocol v1 over them (the only importer of ``serial``).

Importing this module registers :mod:`smarig.urlhandler` with pyserial, so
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

if "smarig.urlhandler" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("smarig.urlhandler")

DEFAULT_TIMEOUT_S = 0.25  # read timeout: how long one poll() may block on a silent port
#: Write timeout: a port that stops accepting bytes (a stalled USB adapter, a board
#: that stopped reading) fails the write after this long instead of blocking the
#: host forever; the safe stop's two writes take at most twice this.
WRITE_TIMEOUT_S = 0.5
HELLO_RETRY_S = 0.5  # resend H this often (the Mega's bootloader eats the first one after a reset)
HELLO_RETRY_FRAMES = 10  # ... or after this many frames without a reply (virtual time)
LEGACY_LOOP_HZ = 25  # the thesis sketch loops about every 40 ms
_PORT_HINT = "run `smarig ports` to list the serial ports"


def _errno_of(exc: BaseException) -> int | None:
    for e in (exc, exc.__cause__, exc.__context__):
        if isinstance(e, OSError) and e.errno:
            return e.errno
    m = re.search(r"\[Errno (\d+)\]", str(exc))
    return int(m.group(1)) if m else None


def _explain_open(url: str, exc: BaseException) -> str:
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
        raise TransportError(_explain_open(url, exc)) from exc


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
        self._closed = False
        self._write_stuck = False

    @property
    def stats(self) -> ReaderStats:
        """The reader's counters (lines, frames, bad_lines, bad_reasons, resets, missed_frames)."""
        return self.reader.stats

    @property
    def mode(self) -> ProtocolMode:
        """Protocol in use (``AUTO`` until detected)."""
        return self.reader.mode

    def _vanished(self, exc: BaseException) -> TransportError:
        return TransportError(
            f"port {self.url} vanished: {exc}; check the USB cable and the board's power"
        )

    # ------------------------------------------------------------------ I/O

    def poll(self) -> list[Item]:
        """Read what the port has (blocking up to its timeout for the first byte); decode it."""
        port = self.port
        try:
            data = port.read(max(1, port.in_waiting))
            if data:
                more = port.in_waiting
                if more:
                    data += port.read(more)
        except (serial.SerialException, OSError) as exc:
            raise self._vanished(exc) from exc
        if not data:
            return []
        return self.reader.feed(data)

    def send(self, cmd: Command) -> None:
        """Send one command (for the legacy sketch: duties as ``p1,p2,p3``; others skipped)."""
        if self.reader.mode is ProtocolMode.LEGACY:
            if isinstance(cmd, SetDuties):
                duties = cmd.duties[:LEGACY_CHANNELS]
            elif isinstance(cmd, Stop):
                duties = (0,) * LEGACY_CHANNELS
            else:
                log.debug("legacy sketch has no %s command: not sent", type(cmd).__name__)
                return
            line = format_legacy_command(duties)
            self.reader.remember_legacy_duties(duties)
        else:
            line = format_command(cmd)
        self.write(line)
        self.commands_sent += 1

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
        """Ask for the hello line; for the legacy sketch, synthesise one from its frames.

        Sends ``H`` (again every 0.5 s or 10 frames), reads until the reply
        (or until ``abort()`` returns True, e.g. the operator pressed Ctrl-C);
        items read meanwhile are dropped (they are counted in :attr:`stats`).

        Returns
        -------
        Hello or None
            None when neither a hello nor a legacy frame came within ``timeout_s``
            (wall clock).
        """
        deadline = time.monotonic() + timeout_s
        legacy = self.reader.mode is ProtocolMode.LEGACY
        next_h = 0.0
        frames_since_h = 0
        while True:
            now = time.monotonic()
            if not legacy and (now >= next_h or frames_since_h >= HELLO_RETRY_FRAMES):
                self.send(HelloRequest())
                next_h = now + HELLO_RETRY_S
                frames_since_h = 0
            for item in self.poll():
                if isinstance(item, Hello):
                    log.info("hello from %s: %s", self.url, item)
                    return item
                if isinstance(item, Frame):
                    if self.reader.mode is ProtocolMode.LEGACY:
                        return self._legacy_hello()
                    frames_since_h += 1
            if abort is not None and abort():
                return None
            if time.monotonic() >= deadline:
                log.warning("no hello from %s within %.1f s", self.url, timeout_s)
                return None

    def _legacy_hello(self) -> Hello:
        hello = Hello(
            firmware="legacy-sketch",
            firmware_version="",
            protocol_version=0,
            n_wires=LEGACY_CHANNELS,
            rate_hz=LEGACY_LOOP_HZ,
            watchdog_ms=0,
            pulse=True,
            pulse_us=0,
            pins={},
            legacy=True,
        )
        log.info("%s runs the thesis's legacy sketch (no hello, no watchdog)", self.url)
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
