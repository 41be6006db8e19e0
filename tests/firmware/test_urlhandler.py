"""avrsim:// as a pyserial port: URL grammar, real-time pacing, vanishing, speed."""

from __future__ import annotations

import time

import pytest
import serial
from fwsession import close, open_port

from smarig.protocol import SetDuties
from smarig.types import Flags

pytestmark = pytest.mark.firmware


def test_unknown_key_lists_the_accepted_form():
    with pytest.raises(serial.SerialException) as exc:
        serial.serial_for_url("avrsim://?wirez=sma1")
    msg = str(exc.value)
    assert "wirez" in msg and "elf=" in msg and "vanish_s=" in msg


def test_unknown_preset_and_too_many_wires_are_refused():
    with pytest.raises(serial.SerialException, match="unknown preset"):
        serial.serial_for_url("avrsim://?wires=nosuchwire")
    with pytest.raises(serial.SerialException, match="1..3"):
        serial.serial_for_url("avrsim://?wires=sma1,sma1,sma1,sma1")


def test_missing_elf_is_a_clear_error(tmp_path):
    with pytest.raises(serial.SerialException, match="ELF"):
        serial.serial_for_url(f"avrsim://?wires=sma1,sma2&elf={tmp_path / 'none.elf'}")


def test_port_vanishes_at_vanish_s():
    s = open_port("avrsim://?wires=sma1,sma2&vanish_s=0.5")
    try:
        with pytest.raises(serial.SerialException, match="vanish"):
            s.run_frames(100)
        assert 8 <= len(s.frames) <= 10  # frames of the first 0.5 s only
        assert s.port.device_time_s == pytest.approx(0.5, abs=0.01)
        with pytest.raises(serial.SerialException):
            s.send(SetDuties((0, 0)))
    finally:
        close(s)


def test_realtime_follows_the_wall_clock():
    s = open_port("avrsim://?wires=sma1,sma2&realtime=1")
    try:
        t0 = time.monotonic()
        s.run_frames(10)
        wall = time.monotonic() - t0
        assert s.port.device_time_s == pytest.approx(time.monotonic() - t0, abs=0.1)
        assert wall == pytest.approx(10 * 0.05, abs=0.12)
    finally:
        close(s)


def test_simulated_firmware_runs_faster_than_real_time():
    s = open_port("avrsim://?wires=sma1,sma2&seed=4")
    try:
        s.run_frames(2)
        t_dev, t0 = s.port.device_time_s, time.perf_counter()
        s.run_frames(200, each=lambda f: SetDuties((f.seq % 256, 128)))  # 10 s of firmware time
        speed = (s.port.device_time_s - t_dev) / (time.perf_counter() - t0)
        print(f"avrsim:// two wires at 20 Hz with a host loop: {speed:.1f}x real time")
        assert speed > 1.0
    finally:
        close(s)


def test_dtr_pulse_resets_the_board():
    s = open_port("avrsim://?wires=sma1,sma2")
    try:
        s.run_frames(5, each=lambda f: SetDuties((100, 0)))
        s.run_frames(1)  # the last D has reached the firmware; nothing queued
        assert s.port.bench.machine.level(0) == 100
        s.port.dtr = False
        s.port.dtr = True
        frames = s.run_frames(3)
        boot = [f for f in frames if f.flags & Flags.BOOT]
        assert len(boot) == 1 and boot[0].seq == 0 and boot[0].duties == (0, 0)
        assert s.port.bench.machine.level(0) == 0  # the reset switched the heater off
    finally:
        close(s)


def test_read_timeouts_are_device_time():
    port = serial.serial_for_url("avrsim://?wires=sma1,sma2", timeout=0.2)
    try:
        t0 = port.device_time_s
        data = port.read(10**6)  # cannot be filled: returns after 0.2 s of device time
        assert port.device_time_s - t0 == pytest.approx(0.2, abs=0.01)
        assert data.count(b"\r\n") in (3, 4)  # frames at 50, 100, 150 (, 200) ms
        assert port.in_waiting == 0
        port.timeout = 0
        line = port.read(10**6)  # empty buffer: runs to the end of the next line
        assert line.endswith(b"\r\n") and line.count(b"\n") == 1 and line.startswith(b"F,")
        head = port.read(10)  # empty again: the next line is run for, 10 bytes of it returned
        t = port.device_time_s
        rest = port.read(10**6)  # buffered bytes only: no device time passes
        assert port.device_time_s == t and (head + rest).endswith(b"\r\n")
        assert (head + rest).count(b"\n") == 1
    finally:
        port.close()
        port.bench.close()
