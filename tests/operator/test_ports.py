"""``smarig ports``: each port's description and USB id, likely Arduino boards marked."""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest
import serial.tools.list_ports as lp

from smarig.cli import main
from smarig.cli.ui.portscan import board_name, format_ports, list_ports, port_info


def _raw(device, description="n/a", vid=None, pid=None, serial_number=None, manufacturer=None):
    return SimpleNamespace(device=device, description=description, vid=vid, pid=pid,
                           serial_number=serial_number, manufacturer=manufacturer)


BENCH = [
    _raw("/dev/ttyS0"),
    _raw("/dev/ttyUSB0", "USB2.0-Serial", 0x1A86, 0x7523),
    _raw("/dev/ttyACM0", "Arduino Mega 2560", 0x2341, 0x0042, "75833353035351E0A1A1", "Arduino (www.arduino.cc)"),
    _raw("/dev/ttyUSB1", "FT232R USB UART", 0x0403, 0x6001, "A50285BI"),
    _raw("/dev/ttyACM1", "Pico", 0x2E8A, 0x000A),
    _raw("/dev/ttyACM2", "Mega clone", 0x2A03, 0x0042),
]


@pytest.fixture
def bench_ports(monkeypatch):
    monkeypatch.setattr(lp, "comports", lambda include_links=False: list(BENCH))


@pytest.mark.parametrize(("vid", "pid", "expected"), [
    (0x2341, 0x0042, "Arduino Mega 2560 R3"),
    (0x2341, 0x1234, "Arduino board"),  # a newer Arduino pid: still the vendor
    (0x2A03, 0x0042, "Arduino Mega 2560 R3 (arduino.org)"),
    (0x1A86, 0x7523, "CH340 USB-serial (Arduino clone)"),
    (0x0403, 0x6001, "FTDI FT232R USB-serial (Arduino clone or older board)"),
    (0x2E8A, 0x000A, ""),
    (None, None, ""),
])
def test_board_names(vid, pid, expected):
    assert board_name(vid, pid) == expected


def test_list_ports_marks_boards_first_and_hides_ghost_ports(bench_ports):
    ports = list_ports()
    assert [p.device for p in ports] == ["/dev/ttyACM0", "/dev/ttyACM2", "/dev/ttyUSB0",
                                        "/dev/ttyUSB1", "/dev/ttyACM1"]
    assert ports[0].usb_id == "2341:0042" and ports[0].serial_number == "75833353035351E0A1A1"
    assert [p.device for p in list_ports(include_all=True)][-1] == "/dev/ttyS0"


def test_smarig_ports_table(bench_ports, capsys):
    assert main(["ports"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["PORT", "USB", "ID", "DESCRIPTION", "LIKELY", "BOARD", "STABLE", "NAME"]
    row = {ln.split()[1] if ln.startswith("*") else ln.split()[0]: ln for ln in lines[1:]}
    assert row["/dev/ttyACM0"].startswith("*  /dev/ttyACM0  2341:0042")
    assert "Arduino Mega 2560 R3" in row["/dev/ttyACM0"]
    assert row["/dev/ttyUSB0"].startswith("*  ") and "1A86:7523" in row["/dev/ttyUSB0"]
    assert row["/dev/ttyACM1"].startswith("   /dev/ttyACM1") and "2E8A:000A" in row["/dev/ttyACM1"]
    assert "/dev/ttyS0" not in "\n".join(lines)
    assert not any(ln.startswith("hint:") for ln in lines)


def test_smarig_ports_json_and_empty(monkeypatch, capsys):
    monkeypatch.setattr(lp, "comports", lambda include_links=False: BENCH[:3])
    assert main(["ports", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [(d["device"], d["usb_id"], bool(d["board"])) for d in doc] == [
        ("/dev/ttyACM0", "2341:0042", True), ("/dev/ttyUSB0", "1A86:7523", True)]
    monkeypatch.setattr(lp, "comports", lambda include_links=False: [])
    assert main(["ports"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("(no serial ports found)\nhint: no Arduino-like board found")


def test_format_ports_aligns_columns():
    lines = format_ports([port_info(r, {}) for r in BENCH[1:3]])
    starts = {ln.index("USB") if i == 0 else ln.index(ln.split()[2]) for i, ln in enumerate(lines)}
    assert len(starts) == 1  # the USB ID column starts at the same place on every line
