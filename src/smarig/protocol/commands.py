"""Host-to-device commands of protocol v1 (docs/protocol.md, "Host to device").

:func:`format_command` is the host's side; :func:`parse_command` is the
device's side (used by the emulated firmware), raising :class:`CommandRejected`
with the ``E`` code the firmware answers.

Checks are made in this order, and the first failing one is reported:
``LONG`` (over 64 bytes), ``CRC`` (missing or wrong), ``UNKNOWN`` (letter),
``SYNTAX`` (field not a decimal number, empty, wrong field count for
``R/W/P/S/H``), ``COUNT`` (number of duties, when the wire count is known),
``RANGE``.
"""

from __future__ import annotations

from binascii import crc_hqx
from dataclasses import dataclass

from smarig.errors import ProtocolError
from smarig.protocol.lines import MAX_HOST_LINE, ErrorCode
from smarig.types import PWM_MAX

__all__ = [
    "Command",
    "CommandRejected",
    "HelloRequest",
    "SetDuties",
    "SetPulse",
    "SetRate",
    "SetWatchdog",
    "Stop",
    "format_command",
    "parse_command",
    "RATE_RANGE_HZ",
    "WATCHDOG_RANGE_MS",
]

RATE_RANGE_HZ = (10, 100)
WATCHDOG_RANGE_MS = (50, 1000)  # 1 s at most: docs/operating.md, "Safety"
_DIGITS = b"0123456789"
_DIGITS_COMMA = b"0123456789,"


@dataclass(frozen=True, slots=True)
class SetDuties:
    """``D``: set every wire's PWM duty now.

    Attributes
    ----------
    duties : tuple of int
        0..255 per wire, exactly one per wire of the device.
    """

    duties: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class SetRate:
    """``R``: sample rate, ``hz`` in 10..100 Hz."""

    hz: int


@dataclass(frozen=True, slots=True)
class SetWatchdog:
    """``W``: watchdog timeout, ``ms`` in 50..1000 ms."""

    ms: int


@dataclass(frozen=True, slots=True)
class SetPulse:
    """``P``: measurement pulse on (True) or off (False)."""

    on: bool


@dataclass(frozen=True, slots=True)
class Stop:
    """``S``: every duty to 0 at once."""


@dataclass(frozen=True, slots=True)
class HelloRequest:
    """``H``: ask for the hello line."""


Command = SetDuties | SetRate | SetWatchdog | SetPulse | Stop | HelloRequest


class CommandRejected(ProtocolError):
    """The device rejects a command line (the emulated firmware answers ``E,<code>,<detail>``).

    Attributes
    ----------
    code : ErrorCode
    detail : str
        Short text without commas.
    """

    def __init__(self, code: ErrorCode, detail: str) -> None:
        super().__init__(f"{code.value}: {detail}")
        self.code = code
        self.detail = detail


def _seal(body: bytes) -> bytes:
    return b"%s*%04X\n" % (body, crc_hqx(body, 0))


def format_command(cmd: Command) -> bytes:
    """The command line of ``cmd`` with checksum and ``\\n``.

    Raises
    ------
    ProtocolError
        A value is outside the range docs/protocol.md allows (the host never
        sends what the device would reject).
    """
    if isinstance(cmd, SetDuties):
        d = cmd.duties
        if not d or min(d) < 0 or max(d) > PWM_MAX:
            raise ProtocolError(f"D: expected 1 or more duties in 0..255, got {d!r}")
        return _seal(b"D," + b",".join(b"%d" % int(v) for v in d))
    if isinstance(cmd, SetRate):
        lo, hi = RATE_RANGE_HZ
        if not lo <= cmd.hz <= hi:
            raise ProtocolError(f"R: expected a rate in {lo}..{hi} Hz, got {cmd.hz}")
        return _seal(b"R,%d" % cmd.hz)
    if isinstance(cmd, SetWatchdog):
        lo, hi = WATCHDOG_RANGE_MS
        if not lo <= cmd.ms <= hi:
            raise ProtocolError(f"W: expected a timeout in {lo}..{hi} ms, got {cmd.ms}")
        return _seal(b"W,%d" % cmd.ms)
    if isinstance(cmd, SetPulse):
        return _seal(b"P,%d" % int(bool(cmd.on)))
    if isinstance(cmd, Stop):
        return _seal(b"S")
    if isinstance(cmd, HelloRequest):
        return _seal(b"H")
    raise ProtocolError(f"expected a smarig.protocol command, got {cmd!r}")


def _number(field: bytes, what: str) -> int:
    if not field:
        raise CommandRejected(ErrorCode.SYNTAX, f"empty {what}")
    if field.translate(None, _DIGITS):
        raise CommandRejected(ErrorCode.SYNTAX, f"{what} not a number")
    return int(field)


def _in(value: int, lo: int, hi: int, what: str) -> int:
    if not lo <= value <= hi:
        raise CommandRejected(ErrorCode.RANGE, f"{what} {value} not in {lo}..{hi}")
    return value


def parse_command(line: bytes, n_wires: int | None = None) -> Command:
    """Decode one host command line, as the firmware does.

    Parameters
    ----------
    line : bytes
        One line, with or without its ``\\n`` (a ``\\r`` before it is ignored).
    n_wires : int, optional
        The device's wire count; when given, ``D`` must carry exactly that
        many duties (else ``COUNT``).

    Returns
    -------
    Command

    Raises
    ------
    CommandRejected
        With the ``E`` code and detail the firmware answers.
    """
    if line[-1:] == b"\n":
        line = line[:-1]
    if line[-1:] == b"\r":
        line = line[:-1]
    if len(line) > MAX_HOST_LINE:
        raise CommandRejected(ErrorCode.LONG, f"{len(line)} bytes > {MAX_HOST_LINE}")
    star = line.rfind(b"*")
    if star < 0:
        raise CommandRejected(ErrorCode.CRC, "missing")
    body, tail = line[:star], line[star + 1 :]
    if tail != b"%04X" % crc_hqx(body, 0):
        raise CommandRejected(ErrorCode.CRC, "bad")
    parts = body.split(b",")
    letter, args = parts[0], parts[1:]
    if letter == b"D":
        if args and not body[2:].translate(None, _DIGITS_COMMA) and all(args):
            duties = tuple(map(int, args))  # fast path: well-formed numbers
        else:
            duties = tuple(_number(a, f"duty {i + 1}") for i, a in enumerate(args))
        if not duties:
            raise CommandRejected(ErrorCode.SYNTAX, "no duties")
        if n_wires is not None and len(duties) != n_wires:
            raise CommandRejected(ErrorCode.COUNT, f"{len(duties)} duties for {n_wires} wires")
        if max(duties) > PWM_MAX:
            for i, d in enumerate(duties):
                _in(d, 0, PWM_MAX, f"duty {i + 1}")
        return SetDuties(duties)
    if letter in (b"R", b"W", b"P"):
        if len(args) != 1:
            raise CommandRejected(ErrorCode.SYNTAX, f"{letter.decode()} takes one value")
        value = _number(args[0], "value")
        if letter == b"R":
            return SetRate(_in(value, *RATE_RANGE_HZ, "rate"))
        if letter == b"W":
            return SetWatchdog(_in(value, *WATCHDOG_RANGE_MS, "watchdog"))
        return SetPulse(bool(_in(value, 0, 1, "pulse")))
    if letter in (b"S", b"H"):
        if args:
            raise CommandRejected(ErrorCode.SYNTAX, f"{letter.decode()} takes no value")
        return Stop() if letter == b"S" else HelloRequest()
    shown = "".join(c if c.isalnum() else "?" for c in letter[:8].decode("ascii", "replace"))
    raise CommandRejected(ErrorCode.UNKNOWN, f"command {shown or 'empty'}")
