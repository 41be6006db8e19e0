"""Host commands: format (host side) and parse with E codes (device side).

The legacy sketch's lines and commands: tests/protocol/test_proto_legacy.py.
"""

from __future__ import annotations

import binascii

import pytest
from hypothesis import given
from hypothesis import strategies as st

from smarig.errors import ProtocolError
from smarig.protocol import (
    CommandRejected,
    ErrorCode,
    HelloRequest,
    SetDuties,
    SetPulse,
    SetRate,
    SetWatchdog,
    Stop,
    format_command,
    parse_command,
)


def _sealed(body: bytes) -> bytes:
    return b"%s*%04X\n" % (body, binascii.crc_hqx(body, 0))


@given(st.lists(st.integers(0, 255), min_size=1, max_size=4))
def test_duties_round_trip(duties: list[int]) -> None:
    line = format_command(SetDuties(tuple(duties)))
    assert line.endswith(b"\n") and len(line) - 1 <= 64
    assert parse_command(line, n_wires=len(duties)) == SetDuties(tuple(duties))


@pytest.mark.parametrize(
    "cmd",
    [
        SetRate(10),
        SetRate(100),
        SetWatchdog(50),
        SetWatchdog(1000),
        SetPulse(True),
        SetPulse(False),
        Stop(),
        HelloRequest(),
    ],
)
def test_other_commands_round_trip(cmd: object) -> None:
    assert parse_command(format_command(cmd)) == cmd  # type: ignore[arg-type]


def test_command_bytes_are_as_documented() -> None:
    body = b"D,255,0"
    assert format_command(SetDuties((255, 0))) == b"D,255,0*%04X\n" % binascii.crc_hqx(body, 0)
    assert format_command(Stop()).startswith(b"S*")
    assert format_command(HelloRequest()).startswith(b"H*")


@pytest.mark.parametrize(
    "cmd",
    [
        SetDuties((256,)),
        SetDuties(()),
        SetDuties((-1, 0)),
        SetRate(9),
        SetRate(101),
        SetWatchdog(49),
        SetWatchdog(10001),
    ],
)
def test_host_refuses_to_send_out_of_range(cmd: object) -> None:
    with pytest.raises(ProtocolError):
        format_command(cmd)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "line, code",
    [
        (b"D,255,0\n", ErrorCode.CRC),  # missing
        (b"D,255,0*0000\n", ErrorCode.CRC),  # wrong
        (_sealed(b"D,255,0").lower(), ErrorCode.CRC),
        (_sealed(b"D,25x,0"), ErrorCode.SYNTAX),
        (_sealed(b"D,,0"), ErrorCode.SYNTAX),
        (_sealed(b"D, 1,0"), ErrorCode.SYNTAX),
        (_sealed(b"D"), ErrorCode.SYNTAX),
        (_sealed(b"R"), ErrorCode.SYNTAX),
        (_sealed(b"R,20,1"), ErrorCode.SYNTAX),
        (_sealed(b"S,1"), ErrorCode.SYNTAX),
        (_sealed(b"D,1,2,3"), ErrorCode.COUNT),
        (_sealed(b"D,1"), ErrorCode.COUNT),
        (_sealed(b"D,256,0"), ErrorCode.RANGE),
        (_sealed(b"R,9"), ErrorCode.RANGE),
        (_sealed(b"R,101"), ErrorCode.RANGE),
        (_sealed(b"W,49"), ErrorCode.RANGE),
        (_sealed(b"P,2"), ErrorCode.RANGE),
        (_sealed(b"Q,1"), ErrorCode.UNKNOWN),
        (_sealed(b"d,1,2"), ErrorCode.UNKNOWN),
        (_sealed(b"D," + b"1," * 40 + b"1"), ErrorCode.LONG),
    ],
)
def test_device_side_rejections(line: bytes, code: ErrorCode) -> None:
    with pytest.raises(CommandRejected) as info:
        parse_command(line, n_wires=2)
    assert info.value.code is code
    assert "," not in info.value.detail and info.value.detail


def test_carriage_return_before_newline_is_ignored() -> None:
    line = format_command(SetDuties((1, 2)))
    assert parse_command(line[:-1] + b"\r\n", 2) == SetDuties((1, 2))
