"""The emulated smarig firmware against docs/protocol.md, on a recording stand-in plant."""

from __future__ import annotations

import pytest
from fake_plant import FakePlant
from hypothesis import given, settings
from hypothesis import strategies as st

from smarig.protocol import (
    Ack,
    DeviceReportedError,
    ErrorCode,
    FrameReader,
    HelloRequest,
    SetDuties,
    SetPulse,
    SetRate,
    SetWatchdog,
    Stop,
    format_command,
    seal,
)
from smarig.sim.firmware import PULSE_US, US_PER_BYTE, SmarigFirmware
from smarig.types import Flags, Frame, Hello


class Bench:
    """Drives a firmware like a fast host: one event at a time, decoding what comes out."""

    def __init__(self, n_wires: int = 2, **kw: object) -> None:
        self.plant = FakePlant(n_wires)
        self.fw = SmarigFirmware(self.plant, **kw)  # type: ignore[arg-type]
        self.reader = FrameReader("smarig")
        self.backlog: list[Frame] = []

    def items(self) -> list[object]:
        """Decode what the device sent so far; frames go to the backlog, the rest is returned."""
        out = self.reader.feed(bytes(self.fw.out))
        self.fw.out.clear()
        self.backlog += [i for i in out if isinstance(i, Frame)]
        return [i for i in out if not isinstance(i, Frame)]

    def next_frame(self) -> Frame:
        while not self.backlog:
            self.fw.run_until(self.fw.next_event_us())
            self.items()
        return self.backlog.pop(0)

    def send(self, cmd: object) -> list[object]:
        """Send a command; return the device's answers (the UART has sent them)."""
        return self.send_raw(format_command(cmd))  # type: ignore[arg-type]

    def send_raw(self, line: bytes) -> list[object]:
        self.fw.receive(line)
        self.fw.run_until(self.fw.uart_idle_us)
        return self.items()


def test_boot_frame_and_exact_sample_clock() -> None:
    b = Bench()
    first = b.next_frame()
    assert (first.seq, first.t_ms, first.duties) == (0, 0, (0, 0))
    assert first.flags == Flags.BOOT | Flags.PULSE
    for k in range(1, 200):
        f = b.next_frame()
        assert f.seq == k and f.t_ms == 50 * k
        assert not f.flags & Flags.BOOT
        # the frame reaches the host after sampling (2 x 1.1 ms) and its transmission
        tick = 50_000 * k
        assert tick + 2 * PULSE_US < b.fw.now_us < tick + 2 * PULSE_US + 130 * US_PER_BYTE
    assert b.reader.stats.bad_lines == 0


def test_pulse_on_time_is_folded_into_the_plant_duties() -> None:
    b = Bench()
    b.next_frame()
    b.send(SetDuties((0, 51)))  # wire 2 at 20 %
    b.plant.steps.clear()
    t0 = b.fw.now_us
    for _ in range(20):
        b.next_frame()
        b.send(SetDuties((0, 51)))  # keeps the watchdog fed
    span_s = (b.fw.now_us - t0) * 1e-6
    on = [sum(dt * d[k] for dt, d in b.plant.steps) for k in range(2)]
    assert sum(dt for dt, _ in b.plant.steps) == pytest.approx(span_s, abs=1e-9)
    # 20 pulses of 1.1 ms each; wire 2 also 20 % of the rest
    assert on[0] == pytest.approx(20 * 1.1e-3, rel=1e-9)
    assert on[1] == pytest.approx(20 * 1.1e-3 + 0.2 * (span_s - 20 * 1.1e-3), rel=1e-9)


def test_pulse_off_reads_taps_at_the_pwm_phase_and_adds_no_heat() -> None:
    b = Bench()
    b.next_frame()
    assert b.send(SetPulse(False)) == [Ack("P", 0)]
    b.send(SetDuties((0, 255)))
    b.plant.steps.clear()
    f = b.next_frame()
    assert not f.flags & Flags.PULSE
    assert f.taps[0] == (1023, 1023, 1023)  # MOSFET off: no current, every tap at the supply
    assert f.taps[1][1] < 1000  # fully on: current flows
    assert sum(dt * d[0] for dt, d in b.plant.steps) == 0.0


def test_watchdog_trips_after_300_ms_of_silence_and_resumes_only_on_d() -> None:
    b = Bench()
    b.next_frame()
    b.send(SetDuties((255, 128)))
    cmd_ms = b.fw.millis()
    frames = [b.next_frame() for _ in range(12)]
    tripped = [f for f in frames if f.flags & Flags.WATCHDOG]
    first = tripped[0]
    assert first.t_ms - cmd_ms >= 300 and first.t_ms - 50 - cmd_ms < 300
    assert first.duties == (0, 0)
    assert all(f.duties == (255, 128) for f in frames if f.t_ms < first.t_ms)
    assert all(
        f.flags & Flags.WATCHDOG and f.duties == (0, 0) for f in frames if f.t_ms >= first.t_ms
    )
    # other valid commands feed the watchdog but do not clear the flag or resume heating
    b.send(HelloRequest())
    b.send(SetRate(20))
    f = b.next_frame()
    assert f.flags & Flags.WATCHDOG and f.duties == (0, 0)
    b.send(SetDuties((10, 0)))
    f = b.next_frame()
    assert not f.flags & Flags.WATCHDOG and f.duties == (10, 0)


def test_watchdog_is_armed_from_power_up() -> None:
    b = Bench()
    frames = [b.next_frame() for _ in range(8)]
    assert [bool(f.flags & Flags.WATCHDOG) for f in frames] == [False] * 6 + [True] * 2
    assert frames[6].t_ms == 300


def test_host_answering_every_frame_keeps_the_watchdog_fed() -> None:
    b = Bench()
    for _ in range(400):
        f = b.next_frame()
        b.send(SetDuties((200, 0)))
        assert not f.flags & Flags.WATCHDOG or f.seq < 8
    assert f.duties == (200, 0)


def test_watchdog_timeout_command() -> None:
    b = Bench()
    b.next_frame()
    assert b.send(SetWatchdog(1000)) == [Ack("W", 1000)]
    b.send(SetDuties((1, 1)))
    cmd_ms = b.fw.millis()
    frames = [b.next_frame() for _ in range(25)]
    first = next(f for f in frames if f.flags & Flags.WATCHDOG)
    assert 1000 <= first.t_ms - cmd_ms < 1050


@pytest.mark.parametrize(
    "line, code",
    [
        (b"D,1,2\n", ErrorCode.CRC),
        (seal(b"D,1,2,3", b"\n"), ErrorCode.COUNT),
        (seal(b"D,1,x", b"\n"), ErrorCode.SYNTAX),
        (seal(b"R,5", b"\n"), ErrorCode.RANGE),
        (seal(b"Z", b"\n"), ErrorCode.UNKNOWN),
        (b"D," + b"9," * 40 + b"9\n", ErrorCode.LONG),
    ],
)
def test_bad_commands_get_an_error_line_and_the_cmd_error_flag(
    line: bytes, code: ErrorCode
) -> None:
    b = Bench()
    b.next_frame()
    b.send(SetDuties((5, 5)))
    items = b.send_raw(line)
    assert len(items) == 1 and isinstance(items[0], DeviceReportedError)
    assert items[0].code is code
    f = b.next_frame()
    assert f.flags & Flags.CMD_ERROR and f.duties == (5, 5)  # rejected: nothing changed
    assert not b.next_frame().flags & Flags.CMD_ERROR


def test_rejected_commands_do_not_feed_the_watchdog() -> None:
    b = Bench()
    b.next_frame()
    b.send(SetDuties((5, 5)))
    cmd_ms = b.fw.millis()
    for _ in range(8):
        b.send_raw(b"D,5,5*0000\n")
        f = b.next_frame()
    assert f.flags & Flags.WATCHDOG and f.t_ms - cmd_ms >= 300


def test_long_line_split_across_writes_is_one_error_and_the_next_line_works() -> None:
    b = Bench()
    b.next_frame()
    for _ in range(5):
        b.fw.receive(b"1234567890" * 3)
    assert b.send_raw(b"") == []  # answered at the newline, as the firmware does
    errors = b.send_raw(b"tail\n" + format_command(SetDuties((7, 8))))
    assert [e.code for e in errors] == [ErrorCode.LONG]
    assert b.next_frame().duties == (7, 8)
    # exactly 64 bytes plus \r\n is accepted (leading zeros are still numbers), 65 is not
    line = seal(b"D," + b"0" * 54 + b"1,2", b"\r\n")
    assert len(line) == 64 + 2
    assert b.send_raw(line) == []
    assert b.next_frame().duties == (1, 2)
    errors = b.send_raw(seal(b"D," + b"0" * 55 + b"1,2", b"\r\n"))
    assert [e.code for e in errors] == [ErrorCode.LONG]  # type: ignore[attr-defined]


def test_rate_change_acks_and_moves_the_clock() -> None:
    b = Bench()
    b.next_frame()
    assert b.send(SetRate(50)) == [Ack("R", 50)]
    ts = [b.next_frame().t_ms for _ in range(10)]
    assert {b - a for a, b in zip(ts, ts[1:], strict=False)} == {20}
    assert ts[0] == 20
    b.send(SetRate(10))
    ts = [b.next_frame().t_ms for _ in range(5)]
    assert {b - a for a, b in zip(ts, ts[1:], strict=False)} == {100}


def test_hello_reply_and_stop() -> None:
    b = Bench()
    b.next_frame()
    (h,) = b.send(HelloRequest())
    assert isinstance(h, Hello)
    assert (h.firmware, h.protocol_version, h.n_wires, h.rate_hz, h.watchdog_ms) == (
        "smarig-sim",
        1,
        2,
        20,
        300,
    )
    assert h.pulse and h.pulse_us == 1100
    assert h.pins == {"pwm": "11:12", "taps": "A0:A1:A2:A3:A4:A5", "disp": "A6", "load": "A7"}
    b.send(SetDuties((255, 255)))
    assert b.next_frame().duties == (255, 255)
    assert b.send(Stop()) == [Ack("S")]
    assert b.next_frame().duties == (0, 0)


def test_board_reset_restarts_seq_and_clock() -> None:
    b = Bench()
    for _ in range(10):
        b.next_frame()
    b.fw.reset()
    f = b.next_frame()
    assert (f.seq, f.t_ms) == (0, 0) and f.flags & Flags.BOOT
    assert b.reader.stats.resets == 1


def test_three_wires_at_100_hz_fit_the_uart_but_a_reply_flood_overruns_it() -> None:
    b = Bench(n_wires=3, rate_hz=100)
    frames = [b.next_frame() for _ in range(50)]
    # ~80-byte frames every 10 ms: 70 % of 115200 baud, no overrun, exact clock
    assert not any(f.flags & Flags.OVERRUN for f in frames)
    assert [f.t_ms for f in frames] == [10 * k for k in range(50)]
    for _ in range(5):
        b.fw.receive(format_command(HelloRequest()))  # 5 x ~80 bytes > 256-byte queue
    later = [bool(b.next_frame().flags & Flags.OVERRUN) for _ in range(15)]
    assert later[0]  # the next frame says the queue was full
    assert not any(later[-5:])  # and the flag clears once the queue has drained


@settings(max_examples=100, deadline=None)
@given(st.lists(st.binary(max_size=90), max_size=12), st.integers(0, 30))
def test_any_host_bytes_get_valid_device_lines_only(chunks: list[bytes], frames: int) -> None:
    b = Bench()
    b.next_frame()
    for chunk in chunks:
        b.send_raw(chunk)
    for _ in range(frames):
        b.next_frame()
    # whatever the host sent, every byte the device sent parsed as a valid line
    assert b.reader.stats.bad_lines == 0
    assert b.reader.stats.missed_frames == 0


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.one_of(
            st.builds(SetDuties, st.tuples(st.integers(0, 255), st.integers(0, 255))),
            st.builds(SetRate, st.integers(10, 100)),
            st.builds(SetWatchdog, st.integers(50, 1000)),
            st.builds(SetPulse, st.booleans()),
            st.just(Stop()),
            st.just(HelloRequest()),
        ),
        max_size=10,
    )
)
def test_every_valid_command_but_d_gets_exactly_one_reply(cmds: list[object]) -> None:
    b = Bench()
    b.next_frame()
    for cmd in cmds:
        replies = b.send(cmd)
        assert len(replies) == (0 if isinstance(cmd, SetDuties) else 1)
        assert not any(isinstance(r, DeviceReportedError) for r in replies)


@pytest.mark.parametrize(
    "n, pins",
    [  # PINS_TEXT of firmware/arduino_mega/smarig/smarig.ino
        (1, "pwm=11;taps=A0:A1:A2;disp=A6;load=A7"),
        (2, "pwm=11:12;taps=A0:A1:A2:A3:A4:A5;disp=A6;load=A7"),
        (3, "pwm=11:12:13;taps=A0:A1:A2:A3:A4:A5:A8:A9:A10;disp=A6;load=A7"),
    ],
)
def test_hello_pin_map_is_the_firmwares(n: int, pins: str) -> None:
    from smarig.protocol import format_hello

    b = Bench(n_wires=n)
    line = format_hello(b.fw.hello())
    assert line.split(b",", 9)[9].split(b"*")[0].decode() == pins


def test_a_pulse_over_a_whole_step_never_asks_the_plant_for_more_than_full_on() -> None:
    # 115/255 + (1 - 115/255) x 477 / 477 is 1 + 2**-52 in floating point: the firmware
    # clamps it (found by the hypothesis test above, through the fake plant's range check)
    b = Bench()
    fw = b.fw
    fw.duties = [115, 115]
    start = fw._plant_us
    fw._pulse_windows = [(start, start + 2000), (start, start + 2000)]
    fw._run_plant(start + 477)  # a step wholly inside both wires' pulses
    dt, ds = b.plant.steps[-1]
    assert dt == pytest.approx(477e-6) and ds == (1.0, 1.0)
