"""Malformed, overlong and out-of-range commands: rejected with E lines, no reset, no stuck output.

The device-side reference is :func:`smarig.protocol.parse_command` (the
decoder ``sim://`` uses): the firmware must answer every line with the same
``E`` code it gives.
"""

from __future__ import annotations

import random
from binascii import crc_hqx

import pytest

from smarig.protocol import CommandRejected, SetDuties, Stop, parse_command
from smarig.types import Flags

pytestmark = pytest.mark.firmware

URL = "avrsim://?wires=sma1,sma2&ambient=24&seed=2"


def sealed(body: bytes) -> bytes:
    return b"%s*%04X\n" % (body, crc_hqx(body, 0))


BAD_LINES = [
    b"hello there\n",  # no checksum
    b"D,10,20*0000\n",  # wrong checksum
    b"D,10,20*%04x\n" % crc_hqx(b"D,10,20", 0),  # lower-case checksum
    sealed(b"D,256,0"),  # out of range
    sealed(b"D,10"),  # count
    sealed(b"D,10,20,30"),  # count
    sealed(b"D,1x,20"),  # syntax
    sealed(b"D,,20"),  # empty field
    sealed(b"D,-1,20"),  # sign: not a number
    sealed(b"D"),  # no duties
    sealed(b"D,99999999999,0"),  # huge
    sealed(b"R,5"),
    sealed(b"R,101"),
    sealed(b"R"),
    sealed(b"W,49"),
    sealed(b"W,10001"),
    sealed(b"W,1001"),  # over the 1 s cap (docs/operating.md, "Safety")
    sealed(b"P,2"),
    sealed(b"S,1"),
    sealed(b"H,1"),
    sealed(b"X,1"),
    sealed(b"d,10,20"),
    sealed(b"DD,1,2"),
    sealed(b""),
    b"D," + b"1" * 80 + b"\n",  # overlong
    sealed(b"D,10,20," + b"0" * 60),  # overlong with a valid checksum
]


def _reference_code(line: bytes) -> str:
    with pytest.raises(CommandRejected) as exc:
        parse_command(line, n_wires=2)
    return exc.value.code.value


def _random_garbage(seed: int, n: int) -> list[bytes]:
    rng = random.Random(seed)
    alphabet = b"DRWPSH,*0123456789ABCDEF \r\x00\xff"
    out = []
    for _ in range(n):
        body = bytes(rng.choice(alphabet) for _ in range(rng.randint(1, 30)))
        body = body.replace(b"\n", b"")
        line = sealed(body) if rng.random() < 0.5 else body + b"\n"
        try:
            parse_command(line, n_wires=2)
        except CommandRejected:
            out.append(line)
    return out


def test_bad_lines_get_the_reference_error_codes(open_session):
    s = open_session(URL)
    s.run_frames(2)
    lines = BAD_LINES + _random_garbage(7, 40)
    codes = []
    for line in lines:
        before = len(s.errors)
        s.send(line)
        s.wait_for(lambda n=before: len(s.errors) > n, max_frames=3)
        codes.append(s.errors[-1].code.value)
        assert len(s.errors) == before + 1, f"one E line per bad line: {line!r}"
    assert codes == [_reference_code(line) for line in lines]
    s.run_frames(1)
    frames = s.frames
    assert [f.seq for f in frames] == list(range(len(frames))), "no reset: seq keeps counting"
    assert not any(f.flags & Flags.BOOT for f in frames[1:])
    # CMD_ERROR is set in exactly the frames that follow one or more E lines
    errors_before = [0] * len(frames)
    for seen, item in s.log:
        if type(item).__name__ == "DeviceReportedError" and seen < len(frames):
            errors_before[seen] += 1
    assert [bool(f.flags & Flags.CMD_ERROR) for f in frames] == [n > 0 for n in errors_before]
    assert sum(errors_before) == len(lines)
    assert all(f.duties == (0, 0) for f in frames), "a rejected command changes nothing"
    assert s.reader.stats.bad_lines == 0


def test_garbage_does_not_leave_an_output_stuck(open_session):
    s = open_session(URL)
    s.run_frames(1)
    bench = s.port.bench
    s.send(SetDuties((200, 60)))
    s.run_frames(2)
    assert s.frames[-1].duties == (200, 60)
    rng = random.Random(3)
    blob = bytes(rng.randrange(256) for _ in range(3000)).replace(b"\n", b"\r")
    s.send(blob + b"\n")
    s.send(SetDuties((0, 90)))
    s.wait_for(lambda: s.frames[-1].duties == (0, 90), max_frames=6)
    assert any(e.code.value == "LONG" for e in s.errors)
    # between samples the MOSFET drives follow the commanded duties exactly
    s.run_frames(1)
    assert (bench.machine.level(0), bench.machine.level(1)) == (0, 90)
    s.send(Stop())
    s.wait_for(lambda: s.acks and s.acks[-1].command == "S", max_frames=3)
    s.run_frames(1)
    assert s.frames[-1].duties == (0, 0)
    assert (bench.machine.level(0), bench.machine.level(1)) == (0, 0)
    assert not any(f.flags & Flags.BOOT for f in s.frames[1:])


def test_flood_of_commands_keeps_the_sample_clock(open_session):
    """A host sending far more than one line per sample: frames keep their period."""
    s = open_session(URL)
    s.run_frames(1)

    def burst(f):
        return b"".join(sealed(b"D,%d,%d" % (f.seq % 256, 255 - f.seq % 256)) for _ in range(6))

    frames = s.run_frames(40, each=burst)
    dt = [b.t_ms - a.t_ms for a, b in zip(frames, frames[1:], strict=False)]
    assert all(49 <= d <= 51 for d in dt)
    assert not any(f.flags & (Flags.CMD_ERROR | Flags.BOOT) for f in frames[1:])
