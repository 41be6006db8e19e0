"""FrameReader: fuzzed byte streams, partial lines, garbage, resets, protocol detection."""

from __future__ import annotations

import logging

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sketchlines import SketchPrinter, wire_readings

from smarig.protocol import (
    Ack,
    DeviceReportedError,
    FrameReader,
    ProtocolMode,
    ResetEvent,
    format_ack,
    format_frame,
)
from smarig.types import Flags, Frame, Hello

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def make_frames(n: int, start: int = 0, n_wires: int = 2, boot: bool = False) -> list[Frame]:
    out = []
    for i in range(start, start + n):
        flags = Flags.PULSE | (Flags.BOOT if boot and i == start else Flags.NONE)
        taps = tuple(((i * 7 + k) % 1024, (i * 3 + k) % 1024, k) for k in range(n_wires))
        out.append(Frame(i, 50 * i, flags, taps, i % 1024, (2 * i) % 1024, (i % 256,) * n_wires))
    return out


def feed_all(reader: FrameReader, chunks: list[bytes]) -> list[object]:
    items: list[object] = []
    for c in chunks:
        items += reader.feed(c)
    return items


def split_at(data: bytes, cuts: list[int]) -> list[bytes]:
    cuts = sorted({c % (len(data) + 1) for c in cuts})
    out, prev = [], 0
    for c in cuts + [len(data)]:
        out.append(data[prev:c])
        prev = c
    return out


@FUZZ
@given(st.binary(max_size=3000), st.sampled_from(list(ProtocolMode)))
def test_random_bytes_never_raise(data: bytes, mode: ProtocolMode) -> None:
    reader = FrameReader(mode)
    items = feed_all(reader, [data[i : i + 37] for i in range(0, len(data), 37)])
    st_ = reader.stats
    assert st_.n_bytes == len(data)
    assert st_.bad_lines == sum(st_.bad_reasons.values())
    assert st_.lines <= data.count(b"\n") + 1 + len(data) // 480
    assert all(isinstance(i, (Frame, Hello, Ack, DeviceReportedError, ResetEvent)) for i in items)


@FUZZ
@given(st.integers(1, 60), st.lists(st.integers(0, 10**6), max_size=40), st.integers(1, 4))
def test_random_splits_recover_every_frame(n: int, cuts: list[int], n_wires: int) -> None:
    frames = make_frames(n, n_wires=n_wires)
    stream = b"".join(format_frame(f) for f in frames)
    reader = FrameReader("smarig")
    items = feed_all(reader, split_at(stream, cuts))
    assert items == frames
    assert reader.stats.bad_lines == 0 and reader.stats.frames == n


garbage = st.one_of(
    st.binary(min_size=1, max_size=80).filter(lambda b: b"\n" not in b),
    st.just(b"F,1,2,3*0000"),  # bad checksum
    st.just(b"\x00\xff\xfe"),
    st.just(b"x" * 700),  # overlong
)


@FUZZ
@given(st.integers(2, 40), st.data())
def test_injected_garbage_lines_are_counted_and_frames_kept(n: int, data: st.DataObject) -> None:
    frames = make_frames(n)
    stream = b""
    n_garbage = 0
    for f in frames:
        if data.draw(st.booleans()):
            stream += data.draw(garbage) + b"\r\n"
            n_garbage += 1
        stream += format_frame(f)
    cuts = data.draw(st.lists(st.integers(0, 10**6), max_size=30))
    reader = FrameReader("smarig")
    items = feed_all(reader, split_at(stream, cuts))
    assert items == frames
    assert reader.stats.bad_lines == n_garbage
    assert reader.stats.frames == n


@FUZZ
@given(st.integers(3, 30), st.integers(0, 10**6), st.integers(1, 40))
def test_corrupted_byte_loses_only_its_line(n: int, where: int, flip: int) -> None:
    frames = make_frames(n)
    lines = [format_frame(f) for f in frames]
    k = where % n
    bad = bytearray(lines[k])
    pos = where % (len(bad) - 2)  # keep the line ending
    bad[pos] = (bad[pos] + flip) % 256 or 1
    if bad[pos] == 0x0A:
        bad[pos] = 0x0B
    lines[k] = bytes(bad)
    reader = FrameReader("smarig")
    items = feed_all(reader, lines)
    got = [i for i in items if isinstance(i, Frame)]
    # CRC-16 catches every single-byte error; a lost frame shows as one missed seq
    assert got == frames[:k] + frames[k + 1 :]
    assert reader.stats.bad_lines == 1


def test_partial_first_line_then_frames() -> None:
    frames = make_frames(3, start=10)
    stream = b"".join(format_frame(f) for f in frames)
    reader = FrameReader("auto")
    items = reader.feed(stream[17:])  # opened mid-line
    assert items == frames[1:]
    assert reader.stats.bad_lines == 1 and reader.mode is ProtocolMode.SMARIG


def test_overlong_run_without_newline_is_dropped_with_bounded_memory() -> None:
    reader = FrameReader("smarig")
    for _ in range(100):
        assert reader.feed(b"A" * 1000) == []
    assert len(reader._buf) <= 480
    frames = make_frames(2)
    items = reader.feed(b"tail\n" + b"".join(format_frame(f) for f in frames))
    assert items == frames
    assert reader.stats.bad_reasons["long"] == 1 and reader.stats.bad_lines == 1


def test_reset_mid_stream_is_reported_before_the_boot_frame(caplog: object) -> None:
    before = make_frames(5, start=100)
    after = make_frames(3, start=0, boot=True)
    reader = FrameReader("smarig")
    with caplog.at_level(logging.WARNING):  # type: ignore[attr-defined]
        items = feed_all(reader, [format_frame(f) for f in before + after])
    assert items[:5] == before
    ev = items[5]
    assert isinstance(ev, ResetEvent)
    assert (ev.last_seq, ev.last_t_ms, ev.seq, ev.t_ms) == (104, 5200, 0, 0)
    assert items[6:] == after
    assert reader.stats.resets == 1 and reader.stats.missed_frames == 0
    assert "reset" in caplog.text  # type: ignore[attr-defined]


def test_seq_going_back_without_boot_is_a_reset_and_gap_is_counted() -> None:
    fr = make_frames(10)
    reader = FrameReader("smarig")
    items = feed_all(reader, [format_frame(f) for f in fr[:3] + fr[6:] + fr[:2]])
    assert sum(isinstance(i, ResetEvent) for i in items) == 1
    assert reader.stats.missed_frames == 3
    # a first frame with BOOT is not a mid-stream reset
    reader2 = FrameReader("smarig")
    assert reader2.feed(format_frame(make_frames(1, boot=True)[0]))[0].seq == 0
    assert reader2.stats.resets == 0


def legacy_lines(n: int, t0: int = 0) -> list[bytes]:
    p = SketchPrinter()
    return [p.line(wire_readings(i), t0 + 27 * i, disp=300 + i % 5) for i in range(n)]


def test_auto_detects_legacy_and_numbers_frames() -> None:
    reader = FrameReader("auto")
    items = feed_all(reader, [b"\x00garbage\n"] + legacy_lines(6))
    assert reader.mode is ProtocolMode.LEGACY
    # the first line only gives the second its predecessor (true taps need two lines)
    assert [f.seq for f in items] == [0, 1, 2, 3, 4]  # type: ignore[attr-defined]
    assert all(f.flags == Flags.PULSE and f.n_wires == 3 for f in items)  # type: ignore[attr-defined]
    assert [f.t_ms for f in items] == [27, 54, 81, 108, 135]  # type: ignore[attr-defined]
    assert reader.stats.bad_lines == 1 and reader.stats.missed_frames == 0


def test_auto_detects_smarig_and_then_rejects_legacy_lines() -> None:
    reader = FrameReader("auto")
    frames = make_frames(3)
    items = feed_all(
        reader,
        [format_frame(frames[0])]
        + legacy_lines(2)
        + [format_frame(f) for f in frames[1:]]
        + [format_ack(Ack("R", 50))],
    )
    assert reader.mode is ProtocolMode.SMARIG
    assert items == frames + [Ack("R", 50)]
    assert reader.stats.bad_reasons["no-crc"] == 2


def test_legacy_clock_going_back_is_a_reset() -> None:
    reader = FrameReader("legacy")
    items = feed_all(reader, legacy_lines(4, t0=5000) + legacy_lines(2, t0=3))
    kinds = [type(i).__name__ for i in items]
    assert kinds == ["Frame"] * 3 + ["ResetEvent", "Frame", "Frame"]
    assert items[4].seq == 0  # type: ignore[attr-defined]
    # after the reset the accumulators are zero again: the first line decodes at once
    assert items[4].taps[0] == wire_readings(0)[0]  # type: ignore[attr-defined]
    # the duties come from what the sketch echoed, parsed as the sketch parses it
    p = SketchPrinter()
    r = FrameReader("legacy")
    lines = [p.line(wire_readings(i), 27 * i, echo=e) for i, e in enumerate([b"", b"9,8,7", b""])]
    frames = feed_all(r, lines)
    assert [f.duties for f in frames] == [(9, 8, 7), (9, 8, 7)]  # type: ignore[attr-defined]
