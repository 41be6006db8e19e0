"""The sim:// emulation of the thesis's sketch, and smarig's legacy link driving it.

Both readings of the sketch's silence behaviour (``sketch=stream``: a line every
pass; ``sketch=reply``: silent until a command, one line per command).
"""

from __future__ import annotations

import re
import statistics

import pytest
import serial

from smarig.protocol import ProtocolMode, SetDuties, Stop
from smarig.protocol.legacy import parse_legacy_line
from smarig.transport import open_link
from smarig.types import Frame

READINGS = ("stream", "reply")
BARE = re.compile(rb"^\d+,\d+,\d+$")  # the stream sketch's are padded with leading zeros


def _frames(link, n: int, duties=None) -> list[Frame]:
    got: list[Frame] = []
    while len(got) < n:
        for item in link.poll():
            if isinstance(item, Frame):
                got.append(item)
                if duties is not None:
                    link.send(SetDuties(duties(len(got))))
    return got


def _gaps(frames: list[Frame]) -> list[int]:
    return [b.t_ms - a.t_ms for a, b in zip(frames, frames[1:], strict=False)]


@pytest.mark.parametrize("reading", READINGS)
def test_unpaced_sketch_timing(reading: str) -> None:
    """The sketch's own pace: a host answering every line at once gets about 34 Hz."""
    port = serial.serial_for_url(f"sim://?firmware=legacy&sketch={reading}&settle_s=0", timeout=1)
    port.write(b"100,0,0")
    buf = b""
    stamps = []
    while len(stamps) < 60:
        buf += port.read(max(1, port.in_waiting))
        while b"\r\n" in buf:
            line, buf = buf.split(b"\r\n", 1)
            p = parse_legacy_line(line)
            if p.echo:  # answered line for line: one command per line with an echo
                stamps.append(p.millis)
                port.write(b"100,0,0")
    rate = 1000 / statistics.mean(_gaps_ms(stamps))
    assert 32 <= rate <= 36, rate  # 7 bytes x delay(2) + 29 readings + print + delay(10)
    if reading == "stream":
        # between commands it keeps printing, a pass every ~15 ms
        raw = serial.serial_for_url("sim://?firmware=legacy&sketch=stream&settle_s=0", timeout=1)
        ms = [parse_legacy_line(ln).millis for ln in raw.read(2000).split(b"\r\n")[:-1]]
        assert 62 <= 1000 / statistics.mean(_gaps_ms(ms)) <= 70


def _gaps_ms(ms: list[int]) -> list[int]:
    return [b - a for a, b in zip(ms, ms[1:], strict=False)]


@pytest.mark.parametrize("reading", READINGS)
def test_link_paces_and_sends_one_bare_command_per_line(reading: str) -> None:
    link = open_link(f"sim://?firmware=legacy&sketch={reading}&wires=sma1&settle_s=0")
    link.configure_host(20)
    h = link.hello()
    assert h is not None and h.legacy and h.watchdog_ms == 0 and h.rate_hz == 20
    frames = _frames(link, 100, lambda i: (120 if i % 20 < 10 else 0,))
    gaps = _gaps(frames)
    assert statistics.mean(gaps) == pytest.approx(50, abs=1)
    # reply: paced exactly, less the 2 ms per byte a shorter command saves the pass;
    # stream: one padded command per line makes each pass last about one period
    assert max(gaps[3:]) <= 50 + 4 and min(gaps[3:]) >= 50 - 4
    assert link.legacy_streaming is (reading == "stream")
    dev = link.port.device
    # every command the sketch took was one bare a,b,c: never two in a pass, never H
    assert dev.received and all(BARE.match(c) for c in dev.received)
    assert all(max(len(c), 0) <= 60 for c in dev.received)  # fits the sketch's 64-byte buffer
    assert link.stats.bad_lines == 0 and link.legacy_lines_skipped <= 2
    # the frame's duties are what the sketch applied (parsed from its echo)
    assert {f.duties[0] for f in frames} == {0, 120}
    assert all(0 <= t <= 1023 for f in frames for t in f.taps[0])  # true readings, not 1.5x


@pytest.mark.parametrize("reading", READINGS)
def test_safe_stop_right_behind_a_heat_command(reading: str) -> None:
    link = open_link(f"sim://?firmware=legacy&sketch={reading}&wires=sma1&settle_s=0")
    assert link.hello() is not None
    _frames(link, 5, lambda i: (255,))
    link.send(Stop())  # the runner's safe stop, right after a duty 255 went out
    assert link.legacy_stop_confirmed
    dev = link.port.device
    assert dev.received[-1] == b"0,0,0" and all(BARE.match(c) for c in dev.received)
    assert dev.duties == [0]
    link.send(SetDuties((0,)))  # the runner's D,0 after S: already confirmed, nothing sent
    assert dev.received[-1] == b"0,0,0"


def test_detection_sends_a_legacy_board_nothing_it_would_misparse() -> None:
    link = open_link("sim://?firmware=legacy&sketch=reply&wires=sma1", protocol="auto")
    h = link.hello()
    assert h is not None and h.legacy and link.mode is ProtocolMode.LEGACY
    assert link.port.device.received == [b"0,0,0", b"0,0,0"]  # two lines decide
    s = open_link("sim://?wires=sma1", protocol="auto")
    h2 = s.hello()
    assert h2 is not None and not h2.legacy and s.mode is ProtocolMode.SMARIG
    assert s.bytes_sent == len(b"H*") + 5  # only the hello request: no probe was needed


def test_channel_map_reaches_the_wire_on_sketch_channel_1() -> None:
    link = open_link("sim://?firmware=legacy&wires=sma1&channels=1&settle_s=0")
    link.configure_host(20, (1,))
    assert link.hello() is not None
    frames = _frames(link, 40, lambda i: (200,))
    dev = link.port.device
    assert set(dev.received[-30:]) == {b"0,200,0"}
    assert frames[-1].n_wires == 1 and frames[-1].duties == (200,)
    assert frames[-1].taps[0][1] - frames[-1].taps[0][2] > 100  # current through the shunt


def test_an_unechoed_stop_is_reported_and_tried_again() -> None:
    link = open_link("sim://?firmware=legacy&sketch=reply&wires=sma1&settle_s=0")
    assert link.hello() is not None
    _frames(link, 3, lambda i: (255,))
    dev = link.port.device
    dev.receive = lambda data: None  # the sketch no longer takes commands (hung, cable)
    link.send(Stop())
    assert not link.legacy_stop_confirmed and link.port.device_time_s < 10
    n = link.commands_sent
    link.send(SetDuties((0,)))  # the runner's D,0 after S: another confirmed-stop attempt
    assert link.commands_sent > n and not link.legacy_stop_confirmed
