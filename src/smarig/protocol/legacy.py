"""The thesis's original sketch, as it really behaves (docs/protocol.md, "Legacy firmware").

Device line, printed once per pass of the sketch's loop (``\\r\\n`` ended)::

    x0,y0,z0,millis,disp,x1,y1,z1,x2,y2,z2,<echo>,load

``<echo>`` is the whole command string the sketch received in that pass,
printed as it came, commas included: empty when no command arrived (13
fields, the 12th empty), ``a,b,c`` for one command (15 fields), two commands
run together (``255,0,00,0,0``: 17 fields) and so on. So a line is parsed by
position: 11 fields before the echo, the echo, the last field.

Taps. The sketch never clears its tap accumulators: each printed tap is
``(previous printed value + three new readings) / 3`` (integer division), so
it settles at 1.5 times the reading (up to 1534). :class:`LegacyDecoder`
recovers the true mean reading from two consecutive lines,
``(3 x_k - x_{k-1}) / 3``, to a third of a count; a line whose predecessor
was lost gives no frame.

Host command: ``a,b,c``, three duties, bare (no terminator). The sketch
turns every byte that is not a comma into a digit (``n = n * 10 + (c - '0')``),
so a ``\\n`` corrupts the last duty and two commands in one pass run together;
:func:`sketch_parse` does exactly what the sketch does (the emulation's side
and the host's reading of the echo).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from smarig.errors import ProtocolError
from smarig.protocol.lines import LineError
from smarig.types import PWM_MAX, Flags, Frame

__all__ = [
    "LEGACY_CHANNELS",
    "LEGACY_MIN_FIELDS",
    "LEGACY_TAP_MAX",
    "LegacyDecoder",
    "LegacyLine",
    "analog_write_level",
    "format_legacy_command",
    "format_legacy_line",
    "looks_legacy",
    "parse_legacy_line",
    "sketch_parse",
]

LEGACY_CHANNELS = 3
LEGACY_MIN_FIELDS = 13  # 11 before the echo, the (empty) echo, the load
LEGACY_TAP_MAX = 1534  # the accumulator's fixed point for a reading of 1023: x = (x + 3069) // 3
_HEAD = 11
_MILLIS = 3
_DISP = 4


@dataclass(frozen=True, slots=True)
class LegacyLine:
    """One sketch line split by position (raw printed values).

    Attributes
    ----------
    taps : ((x0, y0, z0), (x1, y1, z1), (x2, y2, z2))
        The printed (accumulated) taps of the three channels.
    millis : int
        ``millis()`` at print time.
    disp, load : int
        Displacement and load ADC counts (single readings).
    echo : bytes
        The command string the sketch received in that pass (``b""``: none).
    """

    taps: tuple[tuple[int, int, int], ...]
    millis: int
    disp: int
    load: int
    echo: bytes


def _uint(field: bytes) -> bool:
    return field.isdigit() and len(field) <= 10


def parse_legacy_line(line: bytes) -> LegacyLine:
    """Split one sketch line by position.

    Raises
    ------
    LineError
        Kind ``legacy`` (not the sketch's shape: fewer than 13 fields, a non-number
        before the echo or at the end, an even field count: the echo held a
        newline and the line was split), ``range`` (a tap over 1534 or a
        displacement or load count over 1023).
    """
    line = line.rstrip(b"\r\n")
    fields = line.split(b",")
    n = len(fields)
    if n < LEGACY_MIN_FIELDS:
        raise LineError("legacy", f"legacy line: {n} fields, expected 13 or more: {line[:60]!r}")
    if n % 2 == 0:
        # the echo of whole commands adds commas in pairs; an even count is a line
        # cut by a newline inside the echo (its other half starts with a comma)
        raise LineError("split", f"legacy line cut inside its echo ({n} fields): {line[:60]!r}")
    head = fields[:_HEAD]
    last = fields[-1]
    if not all(_uint(f) for f in head) or not _uint(last):
        raise LineError(
            "legacy", f"legacy line: expected unsigned integers around the echo: {line[:60]!r}"
        )
    v = [int(f) for f in head]
    load = int(last)
    taps = ((v[0], v[1], v[2]), (v[5], v[6], v[7]), (v[8], v[9], v[10]))
    top = max(max(t) for t in taps)
    if top > LEGACY_TAP_MAX or v[_DISP] > 1023 or load > 1023:
        raise LineError(
            "range",
            f"legacy line: a count out of range (taps <= {LEGACY_TAP_MAX}, displacement and "
            f"load <= 1023): {line[:60]!r}",
        )
    return LegacyLine(taps, v[_MILLIS], v[_DISP], load, b",".join(fields[_HEAD:-1]))


def looks_legacy(line: bytes) -> bool:
    """True when ``line`` (ending stripped) parses as a sketch line."""
    try:
        parse_legacy_line(line)
    except LineError:
        return False
    return True


def analog_write_level(value: int) -> int:
    """What ``analogWrite(pin, value)`` puts on the pin for the sketch's ``int`` value.

    The value is a 16-bit ``int`` on the AVR; 0 drives the pin low, 255 high,
    anything else goes to the 8-bit compare register (its low byte).
    """
    v = ((int(value) + 0x8000) & 0xFFFF) - 0x8000
    if v == 0:
        return 0
    if v == PWM_MAX:
        return PWM_MAX
    return v & 0xFF


def sketch_parse(comdata: bytes) -> tuple[int, int, int] | None:
    """The duties the sketch applies for a received command string.

    Every byte that is not a comma is taken as a digit, ``n = n * 10 + (c - '0')``
    in 16-bit ``int``; each comma moves to the next duty (beyond the third, the
    sketch writes past its array: those values are lost here). The result is
    what ``analogWrite`` makes of each value (:func:`analog_write_level`).

    Returns
    -------
    tuple of int or None
        The three pin levels, or None for an empty string (the sketch keeps its duties).
    """
    if not comdata:
        return None
    num = [0, 0, 0]
    j = 0
    for c in comdata:
        if c == 0x2C:  # ','
            j += 1
        elif j < LEGACY_CHANNELS:
            num[j] = (((num[j] * 10 + (c - 0x30)) + 0x8000) & 0xFFFF) - 0x8000
    return analog_write_level(num[0]), analog_write_level(num[1]), analog_write_level(num[2])


class LegacyDecoder:
    """Sketch lines in, frames with the true tap readings out (one stream's state).

    The printed tap is ``x_k = (x_{k-1} + s_k) // 3`` with ``s_k`` the sum of
    three readings, so ``s_k`` lies in ``3 x_k - x_{k-1} + {0, 1, 2}``; the
    frame carries the mean reading ``round((3 x_k - x_{k-1} + 1) / 3)``, within a
    third of a count of the truth before the rounding to a whole count.

    Parameters
    ----------
    n_channels : int
        Channels to keep (1..3; the sketch prints three).

    Attributes
    ----------
    duties : tuple of int
        The duties the sketch applies now, from the echoes seen (0 at start).
    baselines : int
        Lines used only as the predecessor of the next (first line, after a loss).
    """

    def __init__(self, n_channels: int = LEGACY_CHANNELS) -> None:
        if not 1 <= n_channels <= LEGACY_CHANNELS:
            raise ValueError(f"n_channels: expected 1..{LEGACY_CHANNELS}, got {n_channels}")
        self.n_channels = n_channels
        self.duties: tuple[int, ...] = (0,) * LEGACY_CHANNELS
        self.baselines = 0
        self._prev: LegacyLine | None = None
        self.last_echo: bytes | None = None
        self.echoes: list[tuple[int, bytes]] = []  # (millis, echo) of every line parsed

    def drain_echoes(self) -> list[tuple[int, bytes]]:
        """``(millis, echo)`` of the lines parsed since the previous call, oldest first."""
        out, self.echoes = self.echoes, []
        return out

    def lost(self) -> None:
        """A line was lost or unreadable: the next line can only be a baseline."""
        self._prev = None

    def reset(self) -> None:
        """The board restarted: its accumulators are zero again, its duties 0."""
        self._prev = LegacyLine(((0, 0, 0),) * LEGACY_CHANNELS, 0, 0, 0, b"")
        self.duties = (0,) * LEGACY_CHANNELS

    def decode(self, line: LegacyLine, seq: int) -> Frame | None:
        """The frame of ``line`` (numbered ``seq``), or None when it is a baseline.

        Raises
        ------
        LineError
            Kind ``lost``: the reconstructed reading is outside 0..1023, so a
            line between the two was lost (the line becomes the new baseline).
        """
        applied = sketch_parse(line.echo)
        if applied is not None:
            self.duties = applied
        self.last_echo = line.echo
        self.echoes.append((line.millis, line.echo))
        prev, self._prev = self._prev, line
        if prev is None:
            self.baselines += 1
            return None
        taps = []
        for k in range(self.n_channels):
            t = []
            for a, b in zip(line.taps[k], prev.taps[k], strict=True):
                s = 3 * a - b  # the three readings' sum, less 0..2
                if not -2 <= s <= 3069:
                    raise LineError(
                        "lost",
                        f"legacy taps do not follow from the previous line ({b} -> {a}): "
                        "a line was lost between them",
                    )
                t.append(min(max((2 * s + 5) // 6, 0), 1023))  # round((s + 1) / 3)
            taps.append((t[0], t[1], t[2]))
        return Frame(
            seq, line.millis % 2**32, Flags.PULSE, tuple(taps), line.disp, line.load,
            self.duties[: self.n_channels],
        )  # fmt: skip


def format_legacy_line(
    taps: Sequence[Sequence[int]], millis: int, disp: int, echo: bytes, load: int
) -> bytes:
    """The sketch's line for three channels' printed taps (missing channels print 0)."""
    t = [tuple(tap) for tap in taps[:LEGACY_CHANNELS]]
    t += [(0, 0, 0)] * (LEGACY_CHANNELS - len(t))
    head = (*t[0], millis, disp, *t[1], *t[2])
    return b",".join(b"%d" % f for f in head) + b"," + bytes(echo) + b",%d\r\n" % load


def format_legacy_command(duties: Sequence[int]) -> bytes:
    """The bare host command ``a,b,c`` (no terminator); fewer than three duties pad with 0.

    Raises
    ------
    ProtocolError
        More than three duties or one outside 0..255.
    """
    d = [int(x) for x in duties]
    if len(d) > LEGACY_CHANNELS or any(not 0 <= x <= PWM_MAX for x in d):
        raise ProtocolError(f"legacy command: expected up to 3 duties in 0..255, got {d!r}")
    d += [0] * (LEGACY_CHANNELS - len(d))
    return b"%d,%d,%d" % tuple(d)
