"""Device-to-host lines of protocol v1 (docs/protocol.md): format and parse.

The hot path is :func:`parse_line` on an ``F`` frame: one CRC over the body
(``binascii.crc_hqx``, C), one ``translate`` to reject stray characters, one
``split`` and one ``map(int, ...)``. About 5 µs per two-wire frame on a laptop
core (see tests/protocol/test_proto_speed.py and ``python -m smarig.sim.bench``).
"""

from __future__ import annotations

import enum
from binascii import crc_hqx
from dataclasses import dataclass

from smarig.errors import ProtocolError
from smarig.types import PWM_MAX, Flags, Frame, Hello

__all__ = [
    "MAX_DEVICE_LINE",
    "MAX_HOST_LINE",
    "LineError",
    "PROTOCOL_VERSION",
    "Ack",
    "DeviceReportedError",
    "ErrorCode",
    "crc16",
    "format_ack",
    "format_error",
    "format_frame",
    "format_hello",
    "parse_line",
    "seal",
]

PROTOCOL_VERSION = 1
MAX_DEVICE_LINE = 120  # bytes, without the line ending
MAX_HOST_LINE = 64  # bytes, without the line ending

_U32 = 2**32
_DIGITS_COMMA = b"0123456789,"
_HEX_UPPER = b"0123456789ABCDEF"
# IntFlag construction costs ~1 µs; frames only ever carry 8 bits
_FLAGS = tuple(Flags(i) for i in range(256))


class ErrorCode(str, enum.Enum):
    """Codes of an ``E`` line (docs/protocol.md, "Acknowledgement A and error E")."""

    CRC = "CRC"  # checksum missing or wrong
    SYNTAX = "SYNTAX"  # not a number, stray character, empty field
    RANGE = "RANGE"  # value outside its range
    COUNT = "COUNT"  # wrong number of duties
    LONG = "LONG"  # line over 64 bytes
    UNKNOWN = "UNKNOWN"  # unknown command letter


class LineError(ProtocolError):
    """A device line that does not follow docs/protocol.md.

    Attributes
    ----------
    kind : str
        Short category for counters: ``long``, ``no-crc``, ``crc``, ``syntax``,
        ``fields``, ``range``, ``type``, ``legacy``, ``empty``.
    """

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True, slots=True)
class Ack:
    """An ``A`` line: the device accepted command ``command`` (``"R"``, ``"W"``, ``"P"``, ``"S"``).

    Attributes
    ----------
    command : str
        The command letter acknowledged.
    value : int or None
        The value now in effect (``None`` for ``S``).
    """

    command: str
    value: int | None = None


@dataclass(frozen=True, slots=True)
class DeviceReportedError:
    """An ``E`` line: the device rejected a command line.

    Attributes
    ----------
    code : ErrorCode
        Why it was rejected.
    detail : str
        Short free text from the firmware (no commas).
    """

    code: ErrorCode
    detail: str


def crc16(body: bytes) -> int:
    """CRC-16/XMODEM of ``body`` (poly 0x1021, init 0, no reflection, no xor)."""
    return crc_hqx(body, 0)


def seal(body: bytes, ending: bytes = b"\r\n") -> bytes:
    """Append ``*XXXX`` (the CRC of ``body``) and ``ending`` to ``body``."""
    return b"%s*%04X%s" % (body, crc_hqx(body, 0), ending)


# ------------------------------------------------------------------ formatting


def format_frame(frame: Frame) -> bytes:
    """The ``F`` line of ``frame``, with checksum and ``\\r\\n``."""
    fields = [frame.seq, frame.t_ms, int(frame.flags)]
    for tap in frame.taps:
        fields.extend(tap)
    fields.append(frame.disp)
    fields.append(frame.load)
    fields.extend(frame.duties)
    body = b"F," + b",".join(b"%d" % v for v in fields)
    return seal(body)


def format_hello(hello: Hello) -> bytes:
    """The ``H`` line answering the ``H`` command, with checksum and ``\\r\\n``."""
    pins = ";".join(f"{k}={v}" for k, v in hello.pins.items())
    body = (
        f"H,{hello.firmware},{hello.firmware_version},{hello.protocol_version},"
        f"{hello.n_wires},{hello.rate_hz},{hello.watchdog_ms},{int(hello.pulse)},"
        f"{hello.pulse_us},{pins}"
    )
    return seal(body.encode("ascii"))


def format_ack(ack: Ack) -> bytes:
    """The ``A`` line of ``ack``, with checksum and ``\\r\\n``."""
    body = f"A,{ack.command}" if ack.value is None else f"A,{ack.command},{ack.value}"
    return seal(body.encode("ascii"))


def format_error(err: DeviceReportedError) -> bytes:
    """The ``E`` line of ``err``, with checksum and ``\\r\\n`` (commas in detail become ';')."""
    detail = err.detail.replace(",", ";")
    return seal(f"E,{ErrorCode(err.code).value},{detail}".encode("ascii", "replace"))


# --------------------------------------------------------------------- parsing


def _strip_ending(line: bytes) -> bytes:
    if line[-1:] == b"\n":
        line = line[:-1]
    if line[-1:] == b"\r":
        line = line[:-1]
    return line


def _check(line: bytes) -> bytes:
    """Verify length and checksum; return the body (the part before ``*``)."""
    n = len(line)
    if n > MAX_DEVICE_LINE:
        raise LineError("long", f"line of {n} bytes, longer than the {MAX_DEVICE_LINE}-byte limit")
    if n < 7 or line[-5] != 0x2A:  # '*'
        raise LineError(
            "no-crc", f"expected a line ending in '*XXXX' (checksum), got {line[:40]!r}"
        )
    body = line[:-5]
    tail = line[-4:]
    if b"%04X" % crc_hqx(body, 0) != tail:
        if tail.translate(None, _HEX_UPPER):
            raise LineError("crc", f"checksum {tail!r} is not 4 upper-case hex digits")
        raise LineError(
            "crc", f"bad checksum: line says {tail.decode()}, body has {crc_hqx(body, 0):04X}"
        )
    return body


def _parse_frame(body: bytes) -> Frame:
    if body.translate(None, _DIGITS_COMMA) != b"F":
        raise LineError("syntax", f"frame has a character other than digits and ',': {body[:40]!r}")
    parts = body.split(b",")
    nf = len(parts)
    n = (nf - 6) >> 2
    if nf < 10 or (nf - 6) & 3:
        raise LineError("fields", f"frame has {nf} fields; expected 6 + 4 N (10, 14, 18, ...)")
    try:
        vals = list(map(int, parts[1:]))
    except ValueError:
        raise LineError("syntax", f"frame has an empty field: {body[:40]!r}") from None
    seq, t_ms, flags = vals[0], vals[1], vals[2]
    if seq >= _U32 or t_ms >= _U32:
        raise LineError("range", f"seq {seq} or t_ms {t_ms} is over the uint32 range")
    if flags > 255:
        raise LineError("range", f"flags {flags} out of range 0..255")
    counts = vals[3 : 5 + 3 * n]
    if max(counts) > 1023:
        raise LineError("range", f"an ADC count is over 1023: {max(counts)}")
    duties = vals[5 + 3 * n :]
    if max(duties) > PWM_MAX:
        raise LineError("range", f"a duty is over 255: {max(duties)}")
    it = iter(counts[: 3 * n])
    return Frame(
        seq,
        t_ms,
        _FLAGS[flags],
        tuple(zip(it, it, it, strict=True)),
        counts[-2],
        counts[-1],
        tuple(duties),
    )


def _uint(text: bytes, what: str) -> int:
    if not text or text.translate(None, b"0123456789"):
        raise LineError("syntax", f"{what}: expected a decimal integer, got {text!r}")
    return int(text)


def _parse_hello(body: bytes) -> Hello:
    try:
        text = body.decode("ascii")
    except UnicodeDecodeError:
        raise LineError("syntax", f"hello line is not ASCII: {body[:40]!r}") from None
    parts = text.split(",")
    if len(parts) != 10:
        raise LineError("fields", f"hello line has {len(parts)} fields; expected 10")
    _, firmware, fw_version, proto, n_wires, rate, wd, pulse, pulse_us, pins_text = parts
    nums = [
        _uint(p.encode(), name)
        for p, name in (
            (proto, "protocol"),
            (n_wires, "n_wires"),
            (rate, "rate_hz"),
            (wd, "watchdog_ms"),
            (pulse, "pulse"),
            (pulse_us, "pulse_us"),
        )
    ]
    if nums[4] not in (0, 1):
        raise LineError("range", f"hello pulse: expected 0 or 1, got {nums[4]}")
    pins: dict[str, str] = {}
    if pins_text:
        for item in pins_text.split(";"):
            key, sep, value = item.partition("=")
            if not sep or not key:
                raise LineError("syntax", f"hello pins: expected key=value, got {item!r}")
            pins[key] = value
    return Hello(
        firmware, fw_version, nums[0], nums[1], nums[2], nums[3], bool(nums[4]), nums[5], pins
    )


def _parse_ack(body: bytes) -> Ack:
    parts = body.split(b",")
    if len(parts) not in (2, 3) or len(parts[1]) != 1 or not parts[1].isalpha():
        raise LineError("syntax", f"ack: expected A,<letter>[,<value>], got {body[:40]!r}")
    value = _uint(parts[2], "ack value") if len(parts) == 3 else None
    return Ack(parts[1].decode(), value)


def _parse_error(body: bytes) -> DeviceReportedError:
    parts = body.split(b",")
    if len(parts) != 3:
        raise LineError("fields", f"error line: expected E,<code>,<detail>, got {body[:40]!r}")
    try:
        code = ErrorCode(parts[1].decode("ascii"))
    except (UnicodeDecodeError, ValueError):
        known = ", ".join(c.value for c in ErrorCode)
        raise LineError("syntax", f"error line: code {parts[1]!r} is not one of {known}") from None
    return DeviceReportedError(code, parts[2].decode("ascii", "replace"))


def parse_line(line: bytes) -> Frame | Hello | Ack | DeviceReportedError:
    """Decode one device line (with or without its ``\\r\\n``).

    Parameters
    ----------
    line : bytes
        One line as received.

    Returns
    -------
    Frame, Hello, Ack or DeviceReportedError

    Raises
    ------
    ProtocolError
        The line is too long, has no or a wrong checksum, an unknown type
        letter, or a field out of its range; the message says which.
    """
    body = _check(_strip_ending(line))
    kind = body[:2]
    if kind == b"F,":
        return _parse_frame(body)
    if kind == b"H,":
        return _parse_hello(body)
    if kind == b"A,":
        return _parse_ack(body)
    if kind == b"E,":
        return _parse_error(body)
    raise LineError("type", f"unknown line type {body[:2]!r}; expected F, H, A or E")
