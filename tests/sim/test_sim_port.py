"""The sim:// pyserial port: read/timeout semantics, vanish, determinism, pacing, legacy."""

from __future__ import annotations

import time

import pytest
import serial

import smarig.transport  # noqa: F401  (registers sim://)
from smarig.errors import TransportError
from smarig.protocol import (
    FrameReader,
    ProtocolMode,
    ResetEvent,
    SetDuties,
    SetPulse,
    format_command,
)
from smarig.transport import Link, open_link
from smarig.types import Flags, Frame


def frames_of(data: bytes) -> list[Frame]:
    return [i for i in FrameReader("smarig").feed(data) if isinstance(i, Frame)]


def host_loop(port: serial.SerialBase, n: int, duties: tuple[int, ...] = (128, 0)) -> bytes:
    """A fast host: read(max(1, in_waiting)) then answer D after every frame."""
    raw = b""
    reader = FrameReader("smarig")
    got = 0
    while got < n:
        data = port.read(max(1, port.in_waiting))
        raw += data
        for item in reader.feed(data):
            if isinstance(item, Frame):
                got += 1
                port.write(format_command(SetDuties(duties)))
    return raw


def test_read_one_then_in_waiting_gives_one_whole_frame_per_sample() -> None:
    port = serial.serial_for_url("sim://?wires=sma1,sma2&ambient=24&seed=1", timeout=1)
    for k in range(50):
        first = port.read(max(1, port.in_waiting))
        assert first == b"F"
        rest = port.read(port.in_waiting)
        assert rest.endswith(b"\r\n") and rest.count(b"\n") == 1
        (f,) = frames_of(first + rest)
        assert (f.seq, f.t_ms) == (k, 50 * k)
        assert port.in_waiting == 0
        port.write(format_command(SetDuties((k, 0))))
        # the command written between frames is in effect at the next tick
        if k:
            assert f.duties == (k - 1, 0)
    port.close()


def test_timeouts_follow_pyserial_semantics_in_virtual_time() -> None:
    port = serial.serial_for_url("sim://?seed=2", timeout=0)
    line0 = port.read(200)  # empty buffer, timeout 0: runs to the next line only
    assert line0.startswith(b"F,0,0,") and line0.count(b"\n") == 1
    assert port.read(10) == b"F,1,50,2,1"  # buffer empty again: runs to the next line
    t = port.device_time_s
    assert 0.05 < t < 0.06
    assert len(port.read(5)) == 5 and port.device_time_s == t  # buffered: time stands still
    assert len(port.read(500)) < 100 and port.device_time_s == t  # rest of that line only
    port.timeout = 0.01
    port.reset_input_buffer()
    t = port.device_time_s
    assert port.read(1) == b""  # no frame within 10 ms of device time
    assert port.device_time_s == pytest.approx(t + 0.01, abs=1e-6)
    port.timeout = None
    data = port.read(1000)  # blocks until 1000 bytes: ~16 frames
    assert len(data) == 1000
    port.timeout = 0.5
    t = port.device_time_s
    data = port.read(10**6)  # the timeout ends it: 0.5 s of device time, 10 frames
    assert port.device_time_s == pytest.approx(t + 0.5, abs=1e-6)
    assert 9 <= data.count(b"\n") <= 11
    port.close()


def test_same_seed_same_bytes_and_another_seed_differs() -> None:
    def run(seed: int) -> bytes:
        port = serial.serial_for_url(f"sim://?wires=sma1,sma2&seed={seed}", timeout=1)
        try:
            return host_loop(port, 300, duties=(255, 60))
        finally:
            port.close()

    a, b, c = run(7), run(7), run(8)
    assert a == b
    assert a != c
    assert len(frames_of(a)) == 300


def test_noise_off_gives_constant_taps_at_rest() -> None:
    port = serial.serial_for_url("sim://?wires=sma1&noise=0&seed=3", timeout=1)
    frames = frames_of(host_loop(port, 40, duties=(0,)))
    assert len({f.taps for f in frames}) == 1


def test_vanish_s_raises_on_read_and_write() -> None:
    port = serial.serial_for_url("sim://?vanish_s=1&seed=1", timeout=0.2)
    got = b""
    with pytest.raises(serial.SerialException, match="disconnected"):
        while True:
            got += port.read(max(1, port.in_waiting))
            port.write(format_command(SetDuties((255, 0))))
    frames = frames_of(got)
    assert frames[-1].t_ms <= 1000 and len(frames) >= 19  # frames up to 1 s were delivered
    assert port.device_time_s == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(serial.SerialException):
        port.write(b"S\n")
    with pytest.raises(serial.SerialException):
        port.read(1)
    with pytest.raises(serial.SerialException):
        _ = port.in_waiting


def test_vanished_port_becomes_transport_error_through_the_link() -> None:
    link = open_link("sim://?vanish_s=0.5&seed=1")
    assert link.hello(1.0) is not None
    with pytest.raises(TransportError, match=r"port sim://\?vanish_s=0.5&seed=1 vanished"):
        for _ in range(1000):
            for item in link.poll():
                if isinstance(item, Frame):
                    link.send(SetDuties((1, 1)))
    with pytest.raises(TransportError, match="vanished"):
        link.send(SetDuties((0, 0)))
    link.close()


def test_unknown_url_parameter_lists_the_accepted_ones() -> None:
    with pytest.raises(serial.SerialException) as info:
        serial.serial_for_url("sim://?wires=sma1&temperature=30")
    msg = str(info.value)
    assert "unknown parameter 'temperature'" in msg
    for key in (
        "wires",
        "ambient",
        "seed",
        "noise",
        "pulse",
        "realtime",
        "vanish_s",
        "firmware",
        "rate",
    ):
        assert f"{key}=" in msg
    with pytest.raises(TransportError, match="rate=<Hz, 10..100>"):
        open_link("sim://?rate=5")
    with pytest.raises(TransportError, match="unknown preset 'sma9'"):
        open_link("sim://?wires=sma1,sma9")
    with pytest.raises(TransportError, match="drives 1..3"):
        open_link("sim://?wires=sma1,sma1,sma1,sma1")


def test_rate_and_pulse_parameters_at_power_up() -> None:
    port = serial.serial_for_url("sim://?rate=40&pulse=0&seed=1", timeout=1)
    frames = frames_of(host_loop(port, 10))
    assert [f.t_ms for f in frames] == [25 * k for k in range(10)]
    assert not any(f.flags & Flags.PULSE for f in frames)


def test_measurement_pulse_heats_the_wire() -> None:
    temps = {}
    for pulse in (0, 1):
        port = serial.serial_for_url(f"sim://?wires=sma1&pulse={pulse}&noise=0", timeout=1)
        host_loop(port, 600, duties=(0,))  # 30 s at duty 0
        temps[pulse] = port.plant.truth().temperature_c[0]
    # 1.1 ms of full power every 50 ms (2.2 % of ~5 W, ~0.11 W) warms the 0.5 mm wire by
    # several kelvin in 30 s (hA ~ 0.01 W/K: ~10 K at steady state); pulse off does not
    assert temps[0] == pytest.approx(24.0, abs=1e-6)
    assert 3.0 < temps[1] - temps[0] < 20.0


def test_dtr_pulse_resets_the_board() -> None:
    link = open_link("sim://?seed=1")
    assert link.hello(1.0) is not None
    for _ in range(20):
        link.poll()
    link.port.dtr = False
    link.port.dtr = True
    items: list[object] = []
    while not any(isinstance(i, Frame) for i in items):
        items += link.poll()
    ev = next(i for i in items if isinstance(i, ResetEvent))
    frame = next(i for i in items if isinstance(i, Frame))
    assert frame.seq == 0 and frame.flags & Flags.BOOT and ev.last_seq > 5
    assert link.stats.resets == 1


def test_hello_and_pulse_ack_through_the_link() -> None:
    link = open_link("sim://?wires=sma2&ambient=22", protocol="smarig")
    h = link.hello(1.0)
    assert h is not None and h.n_wires == 1 and h.firmware == "smarig-sim"
    link.send(SetPulse(False))
    acks: list[object] = []
    for _ in range(5):
        acks += [i for i in link.poll() if not isinstance(i, Frame)]
    assert [type(a).__name__ for a in acks] == ["Ack"]


def test_legacy_firmware_lines_and_no_watchdog() -> None:
    # the sketch's own behaviour in detail: tests/legacy/test_sim_sketch.py
    link = open_link("sim://?firmware=legacy&wires=sma1,sma2&seed=4", protocol="auto")
    h = link.hello(1.0)
    assert h is not None and h.legacy and h.watchdog_ms == 0 and link.mode is ProtocolMode.LEGACY
    frames: list[Frame] = []
    while len(frames) < 120:
        for item in link.poll():
            if isinstance(item, Frame):
                frames.append(item)
                if len(frames) == 1:
                    link.send(SetDuties((200, 30, 0)))  # then the host stays quiet
    assert link.stats.bad_lines == 0
    assert frames[-1].duties[:2] == (200, 30)  # the link re-sends the last command
    temps = link.port.plant.truth().temperature_c
    assert temps[0] > temps[1] > 24.5  # the sketch applied both duties
    assert frames[-1].taps[2] == (0, 0, 0)  # channel without a wire
    raw = serial.serial_for_url("sim://?firmware=legacy&sketch=stream", timeout=1).read(200)
    assert raw.split(b"\r\n")[0].count(b",") == 12 and b",," in raw and b"*" not in raw
    assert serial.serial_for_url("sim://?firmware=legacy", timeout=0.2).read(200) == b""


def test_realtime_paces_to_the_wall_clock() -> None:
    port = serial.serial_for_url("sim://?realtime=1&rate=50", timeout=1)
    port.read(1)  # first frame at power-up
    t0 = time.monotonic()
    data = b""
    while data.count(b"\n") < 11:
        data += port.read(max(1, port.in_waiting))
    elapsed = time.monotonic() - t0
    assert 0.17 <= elapsed <= 0.4  # 10 more frames at 50 Hz: 0.2 s
    assert port.device_time_s == pytest.approx(0.02 + elapsed, abs=0.05)


def test_link_over_loop_url_decodes_what_it_gets() -> None:
    link = Link(serial.serial_for_url("loop://", timeout=0.05), protocol="smarig")
    from smarig.protocol import format_frame

    f = Frame(3, 150, Flags.PULSE, ((1, 2, 3),), 4, 5, (6,))
    link.write(format_frame(f) + b"junk\r\n")
    items = link.poll()
    assert items == [f] and link.stats.bad_lines == 1
    link.close()


def _binary_run(url: str) -> float:
    """5 s at full power from t = 1 s, then cooling to 36 s; final displacement, mm."""
    port = serial.serial_for_url(url, timeout=1)
    reader = FrameReader("smarig")
    while port.device_time_s < 36.0:
        for item in reader.feed(port.read(max(1, port.in_waiting))):
            if isinstance(item, Frame):
                t = item.t_ms / 1000
                port.write(format_command(SetDuties((255 if 1.0 <= t < 6.0 else 0,))))
    return port.plant.truth().displacement_mm


def test_substep_ms_reaches_the_plant_and_converges() -> None:
    url = "sim://?wires=sma1&ambient=24&noise=0"
    port = serial.serial_for_url(url + "&substep_ms=5", timeout=1)
    assert port.plant.params.max_substep_s == pytest.approx(0.005)
    d5, d1 = _binary_run(url + "&substep_ms=5"), _binary_run(url + "&substep_ms=1")
    assert d5 == pytest.approx(d1, abs=0.02)  # 5 ms plant steps: within 0.02 mm of 1 ms ones
    assert 0.1 < d1 < 0.9  # mid-way through the martensite return at 30 s after heating
