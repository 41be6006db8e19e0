"""Device lines: CRC, format/parse round trips, precise rejection reasons."""

from __future__ import annotations

import binascii

import pytest
from hypothesis import given
from hypothesis import strategies as st

from smarig.errors import ProtocolError
from smarig.protocol import (
    MAX_DEVICE_LINE,
    Ack,
    DeviceReportedError,
    ErrorCode,
    LineError,
    crc16,
    format_ack,
    format_error,
    format_frame,
    format_hello,
    parse_line,
    seal,
)
from smarig.types import Flags, Frame, Hello

count = st.integers(0, 1023)
duty = st.integers(0, 255)


@st.composite
def frames(draw: st.DrawFn, max_wires: int = 4) -> Frame:
    n = draw(st.integers(1, max_wires))
    return Frame(
        seq=draw(st.integers(0, 2**32 - 1)),
        t_ms=draw(st.integers(0, 2**32 - 1)),
        flags=Flags(draw(st.integers(0, 31))),
        taps=tuple((draw(count), draw(count), draw(count)) for _ in range(n)),
        disp=draw(count),
        load=draw(count),
        duties=tuple(draw(duty) for _ in range(n)),
    )


def test_crc_check_value_of_the_page() -> None:
    # docs/protocol.md: the CRC of "123456789" is 31C3 (CRC-16/XMODEM)
    assert crc16(b"123456789") == 0x31C3
    assert seal(b"123456789") == b"123456789*31C3\r\n"


def test_frame_line_layout_two_wires() -> None:
    f = Frame(41, 2050, Flags.PULSE, ((1023, 452, 41), (1023, 470, 40)), 310, 86, (255, 0))
    line = format_frame(f)
    body = b"F,41,2050,2,1023,452,41,1023,470,40,310,86,255,0"
    assert line == body + b"*%04X\r\n" % binascii.crc_hqx(body, 0)
    assert len(line.split(b",")) == 6 + 4 * 2


@given(frames())
def test_frame_round_trip(frame: Frame) -> None:
    line = format_frame(frame)
    assert len(line) - 2 <= MAX_DEVICE_LINE  # even 4 wires with every field at its maximum
    assert parse_line(line) == frame
    assert parse_line(line.rstrip(b"\r\n")) == frame  # ending optional


def test_hello_ack_error_round_trip() -> None:
    h = Hello(
        "smarig-fw",
        "1.0.0",
        1,
        2,
        20,
        300,
        True,
        1100,
        {"pwm": "11:12", "taps": "A0:A1:A2:A3:A4:A5", "disp": "A6", "load": "A7"},
    )
    assert parse_line(format_hello(h)) == h
    for ack in (Ack("R", 50), Ack("W", 1000), Ack("P", 0), Ack("S")):
        assert parse_line(format_ack(ack)) == ack
    for code in ErrorCode:
        err = DeviceReportedError(code, "some detail")
        assert parse_line(format_error(err)) == err
    # commas in a detail would break the line: they are replaced
    assert parse_line(format_error(DeviceReportedError(ErrorCode.SYNTAX, "a,b"))).detail == "a;b"


def _reason(line: bytes) -> tuple[str, str]:
    with pytest.raises(LineError) as info:
        parse_line(line)
    assert isinstance(info.value, ProtocolError)
    return info.value.kind, str(info.value)


def test_rejections_say_why() -> None:
    good = format_frame(Frame(1, 50, Flags.NONE, ((1, 2, 3),), 4, 5, (6,))).rstrip(b"\r\n")
    kind, msg = _reason(good[:-1] + (b"0" if good[-1:] != b"0" else b"1"))
    assert kind == "crc" and "bad checksum" in msg
    assert _reason(good.lower())[0] in ("crc", "type")
    assert _reason(good[:-5])[0] == "no-crc"
    assert _reason(b"F," + b"1," * 70 + b"1")[0] == "long"
    assert _reason(seal(b"F,1,2,3,4,5,6,7,8", b""))[0] == "fields"  # 9 fields, not 6 + 4N
    assert _reason(seal(b"F,1,2,0,1,2,1024,4,5,6", b""))[0] == "range"  # count over 1023
    assert _reason(seal(b"F,1,2,0,1,2,3,4,5,256", b""))[0] == "range"  # duty over 255
    assert _reason(seal(b"F,1,2,0,1,2,3,4,5,2" + b"," * 0 + b",", b""))[0] in ("syntax", "fields")
    assert _reason(seal(b"F,1,2,0,1,,3,4,5,6", b""))[0] == "syntax"  # empty field
    assert _reason(seal(b"F,1,2,0,1,-2,3,4,5,6", b""))[0] == "syntax"  # stray character
    assert _reason(seal(b"F,4294967296,2,0,1,2,3,4,5,6", b""))[0] == "range"
    assert _reason(seal(b"X,1,2", b""))[0] == "type"
    assert _reason(seal(b"E,WHAT,x", b""))[0] == "syntax"
    assert _reason(seal(b"H,fw,1,1,2,20", b""))[0] == "fields"
    assert _reason(seal(b"A,RR,1", b""))[0] == "syntax"
    assert _reason(b"")[0] == "no-crc"
