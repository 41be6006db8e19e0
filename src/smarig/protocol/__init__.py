"""The serial line protocol v1 (docs/protocol.md): pure logic, no I/O.

- :mod:`.lines`: device lines (``F`` frame, ``H`` hello, ``A`` ack, ``E`` error),
  CRC-16/XMODEM, :func:`format_frame`, :func:`parse_line`.
- :mod:`.commands`: host commands, :func:`format_command` (host side) and
  :func:`parse_command` (device side, with the ``E`` codes).
- :mod:`.legacy`: the thesis's original sketch as it really behaves.
- :mod:`.reader`: :class:`FrameReader`, the streaming decoder.
"""

from smarig.protocol.commands import (
    Command,
    CommandRejected,
    HelloRequest,
    SetDuties,
    SetPulse,
    SetRate,
    SetWatchdog,
    Stop,
    format_command,
    parse_command,
)
from smarig.protocol.legacy import (
    format_legacy_command,
    format_legacy_line,
    parse_legacy_line,
    sketch_parse,
)
from smarig.protocol.lines import (
    MAX_DEVICE_LINE,
    MAX_HOST_LINE,
    PROTOCOL_VERSION,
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
from smarig.protocol.reader import FrameReader, Item, ProtocolMode, ReaderStats, ResetEvent

__all__ = [
    "MAX_DEVICE_LINE",
    "MAX_HOST_LINE",
    "PROTOCOL_VERSION",
    "Ack",
    "Command",
    "CommandRejected",
    "DeviceReportedError",
    "ErrorCode",
    "FrameReader",
    "HelloRequest",
    "Item",
    "LineError",
    "ProtocolMode",
    "ReaderStats",
    "ResetEvent",
    "SetDuties",
    "SetPulse",
    "SetRate",
    "SetWatchdog",
    "Stop",
    "crc16",
    "format_ack",
    "format_command",
    "format_error",
    "format_frame",
    "format_hello",
    "format_legacy_command",
    "format_legacy_line",
    "parse_command",
    "parse_legacy_line",
    "parse_line",
    "seal",
    "sketch_parse",
]
