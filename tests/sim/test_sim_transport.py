"""smarig.transport: opening ports by URL, error messages with a fix, Link basics."""

from __future__ import annotations

import errno

import pytest
import serial

from smarig.errors import TransportError
from smarig.protocol import HelloRequest, ProtocolMode, SetDuties, SetPulse, SetRate
from smarig.transport import Link, explain_open, open_link, open_port


def test_handler_package_is_registered_once() -> None:
    import smarig.transport  # noqa: F401

    assert serial.protocol_handler_packages.count("smarig.sim") == 1
    assert type(serial.serial_for_url("sim://", do_not_open=True)).__module__ == (
        "smarig.sim.protocol_sim"
    )


def test_missing_port_says_how_to_find_one(tmp_path: object) -> None:
    with pytest.raises(TransportError, match="no such port.*smarig ports"):
        open_port("/dev/serial/by-id/usb-Arduino_Mega_not_plugged_in")


def test_unknown_scheme() -> None:
    with pytest.raises(TransportError, match="unknown URL scheme.*sim://"):
        open_port("simm://?wires=sma1")


@pytest.mark.parametrize(
    "code, text, fragment",
    [
        (
            errno.EACCES,
            "could not open port /dev/ttyACM0: [Errno 13] Permission denied",
            "dialout group",
        ),
        (
            errno.EBUSY,
            "could not open port /dev/ttyACM0: [Errno 16] Device or resource busy",
            "port busy",
        ),
        (
            errno.EWOULDBLOCK,
            "Could not exclusively lock port /dev/ttyACM0: [Errno 11]",
            "port busy",
        ),
        (
            errno.ENOENT,
            "could not open port /dev/ttyACM0: [Errno 2] No such file or directory",
            "no such port",
        ),
    ],
)
def test_open_errors_are_one_line_with_a_fix(code: int, text: str, fragment: str) -> None:
    msg = explain_open("/dev/ttyACM0", serial.SerialException(code, text))
    assert fragment in msg and msg.startswith("/dev/ttyACM0: ") and "\n" not in msg


def test_a_legacy_link_sends_nothing_but_duties() -> None:
    port = serial.serial_for_url("loop://", timeout=0.05)
    link = Link(port, protocol="legacy")
    for cmd in (SetRate(50), SetPulse(False), HelloRequest()):
        link.send(cmd)  # the sketch has no such command: skipped
    link.send(SetDuties((255, 7)))  # no line received yet: held, not written
    assert port.read(100) == b"" and link.commands_sent == 0
    link.close()
    link.close()  # idempotent


def test_hello_times_out_to_none_on_a_silent_port() -> None:
    link = Link(serial.serial_for_url("loop://", timeout=0.05), protocol="smarig")
    # loop:// echoes our H commands back: they are not device lines and count as bad
    assert link.hello(timeout_s=0.3) is None
    assert link.stats.bad_lines >= 1


def test_open_link_on_sim() -> None:
    with open_link("sim://?wires=sma1&seed=5", protocol="auto") as link:
        hello = link.hello(1.0)
        assert hello is not None and hello.n_wires == 1 and not hello.legacy
        assert link.mode is ProtocolMode.SMARIG
