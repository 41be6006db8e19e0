"""The thesis's sketch: its lines parsed by position, its taps recovered, its parser emulated.

Every line here is shaped as the sketch prints it (tests/protocol/sketchlines.py):
accumulated taps, the command string echoed with its commas, ``\\r\\n``.
"""

from __future__ import annotations

import pytest
from sketchlines import SketchPrinter, wire_readings

from smarig.errors import ProtocolError
from smarig.protocol import (
    FrameReader,
    HelloRequest,
    ProtocolMode,
    format_command,
    format_legacy_command,
)
from smarig.protocol.legacy import (
    LEGACY_TAP_MAX,
    LegacyDecoder,
    analog_write_level,
    looks_legacy,
    parse_legacy_line,
    sketch_parse,
)
from smarig.protocol.lines import LineError
from smarig.types import Flags


def test_first_line_after_reset_and_the_accumulator_gain() -> None:
    p = SketchPrinter()
    first = p.line([(999, 450, 30)], 14)
    # accumulators start at 0: the first printed tap is one reading's mean / ... (0 + 3r) // 3 = r
    assert first == b"999,450,30,14,300,0,0,0,0,0,0,,86\r\n"
    for i in range(40):
        last = p.line([(999, 450, 30)], 40 + 27 * i)
    # settles at 1.5x the reading: a <= 1023 check would reject a steady wire's frames
    x0 = parse_legacy_line(last).taps[0][0]
    assert x0 == pytest.approx(1.5 * 999, abs=2) and x0 > 1023
    top = SketchPrinter()
    for _ in range(60):
        line = top.line([(1023, 1023, 1023)], 1)
    assert max(parse_legacy_line(line).taps[0]) == LEGACY_TAP_MAX


def test_empty_echo_line_13_fields() -> None:
    line = b"1498,675,45,5321,310,0,0,0,0,0,0,,86\r\n"
    p = parse_legacy_line(line)
    assert p.echo == b"" and p.millis == 5321 and (p.disp, p.load) == (310, 86)
    assert p.taps == ((1498, 675, 45), (0, 0, 0), (0, 0, 0))
    assert looks_legacy(line.rstrip())


def test_15_field_echo_and_two_commands_in_one_pass() -> None:
    one = parse_legacy_line(b"1498,675,45,5321,310,0,0,0,0,0,0,255,0,0,86\r\n")
    assert one.echo == b"255,0,0" and one.load == 86
    two = parse_legacy_line(b"1498,675,45,5321,310,0,0,0,0,0,0,255,0,00,0,0,87\r\n")
    assert two.echo == b"255,0,00,0,0" and two.load == 87
    # two commands run together: the third duty reads "00", the rest is lost
    assert sketch_parse(two.echo) == (255, 0, 0)
    # so a stop sent right behind a heat command does not stop channel 0
    assert sketch_parse(b"255,0,0" + b"0,0,0") == (255, 0, 0)


def test_split_echo_is_joined_or_rejected() -> None:
    # the echo of "255,0,0\n" carries the newline: the printed line comes in two
    head = b"1498,675,45,5321,310,0,0,0,0,0,0,255,0,0"
    with pytest.raises(LineError) as exc:
        parse_legacy_line(head)  # 14 fields: cut inside the echo
    assert exc.value.kind == "split"
    p = SketchPrinter()
    lines = [p.line(wire_readings(i), 27 * i) for i in range(3)]
    acc = p.line(wire_readings(3), 81)  # taps as printed in the split pass
    split = acc.replace(b",,86\r\n", b",255,0,0\n,86\r\n")
    r = FrameReader("legacy")
    frames = [f for ln in lines + [split] for f in r.feed(ln)]
    assert [f.seq for f in frames] == [0, 1, 2] and r.stats.bad_lines == 0
    # the joined line's echo "255,0,0\n" is what the sketch applied: channel 2 gets -38 -> 218
    assert frames[-1].duties == (255, 0, 218)
    assert frames[-1].taps[0] == wire_readings(3)[0]
    # a head with no continuation is one bad line, and the next line only a baseline
    r2 = FrameReader("legacy")
    feed = lines[:2] + [head + b"\r\n", lines[2]]
    got = [f for ln in feed for f in r2.feed(ln)]
    assert r2.stats.bad_reasons["split"] == 1 and len(got) == 1


def test_terminator_is_a_digit_to_the_sketch() -> None:
    assert sketch_parse(b"255,0,0\n") == (255, 0, analog_write_level(-38))
    assert analog_write_level(-38) == 218  # the compare register takes the low byte
    assert sketch_parse(b"255,0,0") == (255, 0, 0)
    assert sketch_parse(b"") is None
    # smarig's hello probe would heat channel 0: the link never sends it to the sketch
    probe = sketch_parse(format_command(HelloRequest()))
    assert probe is not None and probe[0] != 0
    assert format_legacy_command((255, 0)) == b"255,0,0"  # bare, no terminator
    with pytest.raises(ProtocolError):
        format_legacy_command((1, 2, 3, 4))
    with pytest.raises(ProtocolError):
        format_legacy_command((256,))


def test_true_taps_from_consecutive_lines_within_a_third_of_a_count() -> None:
    p = SketchPrinter()
    dec = LegacyDecoder()
    assert dec.decode(parse_legacy_line(p.line(wire_readings(0), 0)), 0) is None  # baseline
    for i in range(1, 200):
        f = dec.decode(parse_legacy_line(p.line(wire_readings(i), 27 * i)), i)
        assert f is not None and f.flags == Flags.PULSE
        assert f.taps[0] == wire_readings(i)[0]
    # readings that differ within one pass: the mean is recovered to a third of a count
    exact = SketchPrinter()
    dec = LegacyDecoder()
    worst = 0.0
    for i in range(300):
        sums = (2990 - i % 11, 1345 + i % 7, 91 + i % 5)  # three readings' sums
        for j in range(3):
            exact.acc[0][j] = (exact.acc[0][j] + sums[j]) // 3
        from smarig.protocol.legacy import format_legacy_line

        f = dec.decode(parse_legacy_line(format_legacy_line(exact.acc, i, 1, b"", 1)), i)
        if f is not None:
            worst = max(worst, *(abs(f.taps[0][j] - sums[j] / 3) for j in range(3)))
    assert worst <= 0.5 + 1 / 3 + 1e-9  # a third of a count, plus the rounding to a count


def test_a_lost_line_is_flagged_not_used() -> None:
    p = SketchPrinter()
    v = [900, 900, 900, 60, 60, 60, 60]  # the wire's v1 drops while line 3 is lost
    lines = [p.line([(v[i], 100, 10)], 27 * i) for i in range(len(v))]
    r = FrameReader("legacy")
    got = [f for ln in lines[:3] + lines[4:] for f in r.feed(ln)]
    # line 4 does not follow from line 2 (3 x4 - x2 < 0): flagged, not decoded into a value
    assert r.stats.bad_reasons["lost"] == 1
    assert [f.taps[0][0] for f in got] == [900, 900, 60, 60]
    # a garbled line makes the next one a baseline (counted as a missed sample)
    r = FrameReader("legacy")
    got = [f for ln in lines[:2] + [b"12,#,3\r\n"] + lines[2:] for f in r.feed(ln)]
    assert r.stats.bad_lines == 1 and r.stats.missed_frames == 1
    assert [f.taps[0][0] for f in got] == [900, 60, 60, 60, 60]


def test_auto_detects_the_sketch_and_rejects_other_shapes() -> None:
    p = SketchPrinter()
    r = FrameReader("auto")
    lines = [p.line(wire_readings(i), 27 * i, echo=b"0,0,0" if i % 2 else b"") for i in range(5)]
    got = [f for ln in [b"\x00garbage\n"] + lines for f in r.feed(ln)]
    assert r.mode is ProtocolMode.LEGACY
    assert len(got) == 4 and r.stats.bad_lines == 1
    for bad in (
        b"1,2,3,4,5,6,7,8,9,10,11,12",  # 12 fields
        b"1,2,3,4,5,6,7,8,9,10,11,,1024",  # load over 1023
        b"1,2,3,4,5,6,7,8,9,10,1535,,0",  # tap over the accumulator's limit
        b"F,1,2,3,4,5,6,7,8,9,10,,12",
    ):
        assert not looks_legacy(bad), bad
