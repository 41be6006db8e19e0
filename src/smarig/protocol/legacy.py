"""The thesis's original sketch (docs/protocol.md, "Legacy firmware"), both ways.

Device line, 13 comma-separated integers, no checksum::

    x0,y0,z0,millis,disp,x1,y1,z1,x2,y2,z2,echo,load

Host line: ``p1,p2,p3\\n`` (three duties 0..255).

A legacy frame carries the taps of the sketch's three channels (channel K is
wire K+1); the reader may keep only the first ``n_wires``. The sketch echoes
one command value only, so :func:`parse_legacy_line` puts ``echo`` in the
first wire's duty and takes the other wires' duties from ``duties`` (the host
passes what it last sent; 0 by default). Every legacy frame has ``PULSE`` set.
"""

from __future__ import annotations

from collections.abc import Sequence

from smarig.errors import ProtocolError
from smarig.protocol.lines import LineError
from smarig.types import Flags, Frame

__all__ = [
    "LEGACY_CHANNELS",
    "LEGACY_FIELDS",
    "format_legacy_command",
    "format_legacy_line",
    "looks_legacy",
    "parse_legacy_command",
    "parse_legacy_line",
]

LEGACY_FIELDS = 13
LEGACY_CHANNELS = 3
_DIGITS_COMMA = b"0123456789,"
_ZEROS = (0,) * LEGACY_CHANNELS


def looks_legacy(line: bytes) -> bool:
    """True when ``line`` (ending stripped) is 13 comma-separated unsigned integers."""
    return (
        not line.translate(None, _DIGITS_COMMA)
        and line.count(b",") == LEGACY_FIELDS - 1
        and b",," not in line
        and line[:1] != b","
        and line[-1:] != b","
    )


def parse_legacy_line(
    line: bytes, seq: int, n_wires: int = LEGACY_CHANNELS, duties: Sequence[int] = _ZEROS
) -> Frame:
    """Decode one legacy line into a :class:`~smarig.types.Frame`.

    Parameters
    ----------
    line : bytes
        One line, with or without ``\\r\\n``.
    seq : int
        Sequence number to give it (the sketch has none; the reader counts).
    n_wires : int
        Keep the taps of the first ``n_wires`` channels (1..3).
    duties : sequence of int
        Duties to report for wires 2.. (the first comes from ``echo``).

    Raises
    ------
    ProtocolError
        Not 13 unsigned integers, or an ADC count over 1023.
    """
    line = line.rstrip(b"\r\n")
    if not looks_legacy(line):
        raise LineError(
            "legacy",
            f"legacy line: expected 13 comma-separated unsigned integers, got {line[:40]!r}",
        )
    v = list(map(int, line.split(b",")))
    x0, y0, z0, millis, disp, x1, y1, z1, x2, y2, z2, echo, load = v
    counts = (x0, y0, z0, disp, x1, y1, z1, x2, y2, z2, load)
    if max(counts) > 1023:
        raise LineError("range", f"legacy line: an ADC count is over 1023: {max(counts)}")
    taps = ((x0, y0, z0), (x1, y1, z1), (x2, y2, z2))[:n_wires]
    d = (min(echo, 255),) + tuple(duties[1:n_wires])
    d = d + (0,) * (n_wires - len(d))
    return Frame(seq, millis % 2**32, Flags.PULSE, taps, disp, load, d)


def format_legacy_line(
    taps: Sequence[Sequence[int]], millis: int, disp: int, echo: int, load: int
) -> bytes:
    """The sketch's output line for three channels' taps (missing channels print 0)."""
    t = [tuple(tap) for tap in taps[:LEGACY_CHANNELS]]
    t += [(0, 0, 0)] * (LEGACY_CHANNELS - len(t))
    fields = (*t[0], millis, disp, *t[1], *t[2], echo, load)
    return b",".join(b"%d" % f for f in fields) + b"\r\n"


def format_legacy_command(duties: Sequence[int]) -> bytes:
    """The host line ``p1,p2,p3\\n``; fewer than three duties are padded with 0.

    Raises
    ------
    ProtocolError
        More than three duties or one outside 0..255.
    """
    d = [int(x) for x in duties]
    if len(d) > LEGACY_CHANNELS or any(not 0 <= x <= 255 for x in d):
        raise ProtocolError(f"legacy command: expected up to 3 duties in 0..255, got {d!r}")
    d += [0] * (LEGACY_CHANNELS - len(d))
    return b"%d,%d,%d\n" % tuple(d)


def parse_legacy_command(line: bytes) -> tuple[int, int, int]:
    """Decode ``p1,p2,p3`` as the sketch does (the emulated legacy firmware's side).

    Raises
    ------
    ProtocolError
        Not three unsigned integers (the emulation then ignores the line).
    """
    parts = line.strip().split(b",")
    if len(parts) != LEGACY_CHANNELS or any(not p.isdigit() for p in parts):
        raise ProtocolError(f"legacy command: expected p1,p2,p3, got {line[:40]!r}")
    d = tuple(min(int(p), 255) for p in parts)
    return d[0], d[1], d[2]
