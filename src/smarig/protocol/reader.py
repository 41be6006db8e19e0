"""Streaming decoder: arbitrary byte chunks in, decoded items out, never raising on bad input.

>>> from smarig.protocol import FrameReader
>>> reader = FrameReader("auto")
>>> items = reader.feed(b"...bytes from the port...")  # doctest: +SKIP

Items are :class:`~smarig.types.Frame`, :class:`~smarig.types.Hello`,
:class:`~smarig.protocol.lines.Ack`, :class:`~smarig.protocol.lines.DeviceReportedError`
and :class:`ResetEvent` (emitted just before the first frame after a board
reset seen mid-stream: ``BOOT`` flag or ``seq`` going back; for the legacy
sketch, its clock going back). Every bad line (partial, garbage, too long,
wrong checksum, out of range) is skipped, counted in :attr:`FrameReader.stats`
by reason and logged. A gap in ``seq`` is counted in ``stats.missed_frames``.
"""

from __future__ import annotations

import collections
import enum
import logging
from dataclasses import dataclass, field

from smarig.protocol.legacy import LEGACY_CHANNELS, LegacyDecoder, looks_legacy, parse_legacy_line
from smarig.protocol.lines import (
    MAX_DEVICE_LINE,
    Ack,
    DeviceReportedError,
    LineError,
    parse_line,
)
from smarig.types import Flags, Frame, Hello

__all__ = ["FrameReader", "ProtocolMode", "ReaderStats", "ResetEvent", "Item"]

log = logging.getLogger(__name__)

# A run of bytes without newline longer than this is dropped at once (bounded memory).
_MAX_BUFFER = 4 * MAX_DEVICE_LINE
# Bad lines logged at WARNING; after that at DEBUG with a WARNING every _LOG_EVERY.
_LOG_FIRST = 20
_LOG_EVERY = 1000
# flag values with BOOT set: a set lookup avoids IntFlag arithmetic (~1 µs) per frame
_BOOT_SET = frozenset(Flags(i) for i in range(256) if i & Flags.BOOT)


class ProtocolMode(str, enum.Enum):
    """Which device protocol the reader expects."""

    SMARIG = "smarig"  # protocol v1 of docs/protocol.md
    LEGACY = "legacy"  # the thesis's original sketch (protocol/legacy.py)
    AUTO = "auto"  # decide from the first valid lines


@dataclass(frozen=True, slots=True)
class ResetEvent:
    """The device reset mid-stream (board reset, power glitch, re-flash).

    Attributes
    ----------
    last_seq, last_t_ms : int
        Sequence number and device clock (ms) of the last frame before the reset.
    seq, t_ms : int
        Those of the first frame after it.
    reason : str
        What showed the reset.
    """

    last_seq: int
    last_t_ms: int
    seq: int
    t_ms: int
    reason: str


Item = Frame | Hello | Ack | DeviceReportedError | ResetEvent


@dataclass
class ReaderStats:
    """Counters of a :class:`FrameReader` (mutable, read them any time).

    Attributes
    ----------
    n_bytes : int
        Bytes fed.
    lines : int
        Complete lines seen (good and bad).
    frames : int
        Frames decoded.
    bad_lines : int
        Lines skipped as bad.
    bad_reasons : collections.Counter
        ``bad_lines`` split by reason (``crc``, ``no-crc``, ``long``, ``syntax``, ...).
    resets : int
        Device resets seen mid-stream.
    missed_frames : int
        Frames missing from the ``seq`` count (gaps).
    recent_bad : deque of (reason, line)
        The last 20 bad lines, for diagnostics.
    """

    n_bytes: int = 0
    lines: int = 0
    frames: int = 0
    bad_lines: int = 0
    bad_reasons: collections.Counter[str] = field(default_factory=collections.Counter)
    resets: int = 0
    missed_frames: int = 0
    recent_bad: collections.deque[tuple[str, bytes]] = field(
        default_factory=lambda: collections.deque(maxlen=20)
    )


class FrameReader:
    """Decode a device byte stream incrementally.

    Parameters
    ----------
    mode : ProtocolMode or str
        ``smarig``, ``legacy`` or ``auto`` (locks on the first valid smarig
        line, or on two consecutive legacy lines).
    legacy_wires : int
        Channels to keep from a legacy frame (the sketch always prints 3).

    Attributes
    ----------
    mode : ProtocolMode
        The protocol in use; ``AUTO`` until detected.
    stats : ReaderStats
    legacy : LegacyDecoder
        The legacy stream's state (true taps from consecutive lines, the duties
        the sketch applies, the last echo). A legacy line that only serves as
        the predecessor of the next (the first one, or the first after a bad
        line) gives no frame and is counted in ``stats.missed_frames``.
    """

    def __init__(self, mode: ProtocolMode | str = ProtocolMode.AUTO, legacy_wires: int = 3):
        self.mode = ProtocolMode(mode)
        if not 1 <= legacy_wires <= LEGACY_CHANNELS:
            raise ValueError(f"legacy_wires: expected 1..{LEGACY_CHANNELS}, got {legacy_wires}")
        self.legacy_wires = legacy_wires
        self.legacy = LegacyDecoder(legacy_wires)
        self._split_head: bytes | None = None  # legacy line cut by a newline in its echo
        self.stats = ReaderStats()
        self._buf = b""
        self._discarding = False  # inside an overlong line, dropping up to the next newline
        self._last_seq: int | None = None
        self._last_t_ms = 0
        self._legacy_seq = 0
        self._pending_legacy: bytes | None = None  # auto mode: first legacy-looking line

    # ------------------------------------------------------------------ feed

    def feed(self, data: bytes) -> list[Item]:
        """Take the next chunk of bytes; return the items completed by it (maybe none)."""
        self.stats.n_bytes += len(data)
        out: list[Item] = []
        if self._buf:
            data = self._buf + data
        if b"\n" not in data:
            self._buf = data
            if len(data) > _MAX_BUFFER:
                self._drop_overlong(data)
            return out
        lines = data.split(b"\n")
        self._buf = lines.pop()
        if self._discarding:
            self._discarding = False
            lines[0] = b""  # tail of an overlong line, already counted
            first = 1
        else:
            first = 0
        for line in lines[first:]:
            self._line(line, out)
        if len(self._buf) > _MAX_BUFFER:
            self._drop_overlong(self._buf)
        return out

    def _drop_overlong(self, data: bytes) -> None:
        self._buf = b""
        if not self._discarding:
            self._discarding = True
            self.stats.lines += 1
            self._bad("long", f"over {_MAX_BUFFER} bytes without a newline", data[:60])

    # ---------------------------------------------------------------- lines

    def _line(self, line: bytes, out: list[Item]) -> None:
        stats = self.stats
        stats.lines += 1
        if line[-1:] == b"\r":
            line = line[:-1]
        mode = self.mode
        try:
            if mode is ProtocolMode.SMARIG:
                item = parse_line(line)
            elif mode is ProtocolMode.LEGACY:
                self._legacy_into(line, out)
                return
            else:
                self._auto(line, out)
                return
        except LineError as exc:
            self._bad(exc.kind, str(exc), line)
            return
        if type(item) is Frame:
            self._frame(item, out)
        else:
            out.append(item)

    def _frame(self, frame: Frame, out: list[Item]) -> None:
        last = self._last_seq
        seq = frame.seq
        if last is not None and seq != last + 1:
            boot = frame.flags in _BOOT_SET
            if boot or seq <= last:
                why = "BOOT flag" if boot else f"seq went back {last} -> {seq}"
                self._reset(why, frame, out)
            else:
                self.stats.missed_frames += seq - last - 1
                log.warning("missed %d frame(s): seq %d -> %d", seq - last - 1, last, seq)
        elif last is not None and frame.flags in _BOOT_SET:
            self._reset("BOOT flag", frame, out)
        self._last_seq = seq
        self._last_t_ms = frame.t_ms
        self.stats.frames += 1
        out.append(frame)

    def _reset(self, why: str, frame: Frame, out: list[Item]) -> None:
        assert self._last_seq is not None
        event = ResetEvent(self._last_seq, self._last_t_ms, frame.seq, frame.t_ms, why)
        self.stats.resets += 1
        log.warning(
            "device reset mid-stream (%s): last frame seq %d t %d ms, now seq %d t %d ms",
            why,
            event.last_seq,
            event.last_t_ms,
            frame.seq,
            frame.t_ms,
        )
        out.append(event)

    def _legacy_into(self, line: bytes, out: list[Item]) -> None:
        head, self._split_head = self._split_head, None
        if head is not None:
            if line[:1] == b",":
                # the second half of a line whose echo held a newline: join them
                self.stats.lines -= 1  # one printed line, counted once
                line = head + b"\n" + line
            else:
                self._bad("split", "legacy line cut inside its echo, no continuation", head)
                self.legacy.lost()
        if len(line) > MAX_DEVICE_LINE:
            raise LineError("long", f"line of {len(line)} bytes, over {MAX_DEVICE_LINE}")
        try:
            parsed = parse_legacy_line(line)
        except LineError as exc:
            if exc.kind == "split" and head is None:
                self._split_head = line  # wait for the other half
                return
            self.legacy.lost()
            raise
        if self._last_seq is not None and parsed.millis < self._last_t_ms:
            self.legacy.reset()
            frame = self.legacy.decode(parsed, 0)
            if frame is None:  # pragma: no cover - reset() gives a predecessor
                return
            self._reset(f"legacy clock went back {self._last_t_ms} -> {frame.t_ms} ms", frame, out)
        else:
            try:
                frame = self.legacy.decode(parsed, self._legacy_seq)
            except LineError:
                self.stats.missed_frames += 1
                raise
            if frame is None:
                if self._last_seq is not None:  # not the stream's first line: one sample lost
                    self.stats.missed_frames += 1
                log.debug("legacy line %r kept as the predecessor of the next", line[:40])
                return
        self._legacy_seq = frame.seq + 1
        self._last_seq = frame.seq
        self._last_t_ms = frame.t_ms
        self.stats.frames += 1
        out.append(frame)

    def _auto(self, line: bytes, out: list[Item]) -> None:
        if b"*" in line:
            item = parse_line(line)  # LineError handled by the caller
            log.info("device protocol detected: smarig (first valid line %r)", line[:40])
            self._drop_pending()
            self.mode = ProtocolMode.SMARIG
            if type(item) is Frame:
                self._frame(item, out)
            else:
                out.append(item)
            return
        if looks_legacy(line) and len(line) <= MAX_DEVICE_LINE:
            if self._pending_legacy is None:
                self._pending_legacy = line
                return
            log.info("device protocol detected: the thesis's legacy sketch (%r)", line[:40])
            self.mode = ProtocolMode.LEGACY
            first, self._pending_legacy = self._pending_legacy, None
            for text in (first, line):
                self._line_legacy_checked(text, out)
            return
        self._drop_pending()
        raise LineError(
            "type", f"neither a smarig line (no '*') nor a legacy sketch line: {line[:40]!r}"
        )

    def _line_legacy_checked(self, line: bytes, out: list[Item]) -> None:
        try:
            self._legacy_into(line, out)
        except LineError as exc:
            self._bad(exc.kind, str(exc), line)

    def _drop_pending(self) -> None:
        if self._pending_legacy is not None:
            pending, self._pending_legacy = self._pending_legacy, None
            self._bad("legacy", "lone legacy-looking line before protocol detection", pending)

    def _bad(self, kind: str, reason: str, line: bytes) -> None:
        stats = self.stats
        stats.bad_lines += 1
        stats.bad_reasons[kind] += 1
        stats.recent_bad.append((kind, bytes(line[:MAX_DEVICE_LINE])))
        n = stats.bad_lines
        if n <= _LOG_FIRST or n % _LOG_EVERY == 0:
            log.warning("bad line #%d skipped (%s): %s; line %r", n, kind, reason, line[:60])
        else:
            log.debug("bad line #%d skipped (%s): %s; line %r", n, kind, reason, line[:60])

    def flush_legacy_pending(self) -> None:
        """Count a lone pending legacy-looking line as bad (call at end of stream)."""
        self._drop_pending()
