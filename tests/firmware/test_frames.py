"""The real firmware in simavr: frames, hello, sample clock, measurement pulse."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from smarig.protocol import HelloRequest, SetDuties, SetPulse, SetRate, SetWatchdog
from smarig.sim.avr import firmware_dir
from smarig.types import Flags

pytestmark = pytest.mark.firmware

URL = "avrsim://?wires=sma1,sma2&ambient=24&seed=1"


def test_hello_reports_power_up_state_and_pin_map(open_session, elf2):
    s = open_session(URL + f"&elf={elf2}")
    s.send(HelloRequest())
    s.wait_for(lambda: s.hellos, max_frames=5)
    h = s.hellos[0]
    assert (h.firmware, h.protocol_version, h.n_wires) == ("smarig-fw", 1, 2)
    assert (h.rate_hz, h.watchdog_ms, h.pulse, h.pulse_us) == (20, 300, True, 1100)
    assert h.pins == {"pwm": "11:12", "taps": "A0:A1:A2:A3:A4:A5", "disp": "A6", "load": "A7"}


def test_frames_stream_from_power_up_with_fixed_period(open_session, elf2):
    s = open_session(URL)
    frames = s.run_frames(41)
    assert s.reader.stats.bad_lines == 0
    assert [f.seq for f in frames] == list(range(41))
    assert frames[0].flags & Flags.BOOT and not any(f.flags & Flags.BOOT for f in frames[1:])
    assert all(f.flags & Flags.PULSE for f in frames)
    t = np.array([f.t_ms for f in frames])
    assert np.all(np.abs(t - t[0] - 50 * np.arange(41)) <= 1)
    assert all(f.n_wires == 2 and len(f.duties) == 2 for f in frames)
    # no command: duties stay 0, and the watchdog trips at the first tick >= 300 ms
    tripped = [f.t_ms for f in frames if f.flags & Flags.WATCHDOG]
    assert tripped and 300 <= tripped[0] < 350 and all(f.duties == (0, 0) for f in frames)


@pytest.mark.parametrize("hz", [20, 100])
def test_sample_period_error_below_one_percent(open_session, elf2, hz):
    s = open_session(URL)
    s.run_frames(2)
    s.send(SetRate(hz))
    s.wait_for(lambda: s.acks, max_frames=3)
    assert (s.acks[0].command, s.acks[0].value) == ("R", hz)
    frames = s.run_frames(4 * hz, each=lambda f: SetDuties((80, 160)))[2:]
    t = np.array([f.t_ms for f in frames], dtype=float)
    period = np.polyfit(np.arange(len(t)), t, 1)[0]
    assert abs(period - 1000 / hz) / (1000 / hz) < 0.01
    assert np.max(np.abs(np.diff(t) - 1000 / hz)) <= 1.0
    assert not any(f.flags & (Flags.OVERRUN | Flags.WATCHDOG) for f in frames)
    assert all(f.duties == (80, 160) for f in frames[2:])


def test_duty_and_pulse_reach_the_plant_as_on_time(open_session, elf2):
    s = open_session(URL)
    s.run_frames(1, each=lambda f: SetDuties((128, 0)))  # in effect ~1 ms after t0
    bench = s.port.bench
    on0 = list(bench.on_time_s)
    t0 = bench.t_s
    frames = s.run_frames(40, each=lambda f: SetDuties((128, 0)))
    dt = bench.t_s - t0
    on = [a - b for a, b in zip(bench.on_time_s, on0, strict=True)]
    n_pulses = len(frames)
    # wire 2 is off except during its measurement pulse: 1.1 ms per sample
    per_pulse = on[1] / n_pulses
    assert per_pulse == pytest.approx(1.1e-3, abs=0.01e-3)  # held to pulse_us = 1100 us
    # wire 1: PWM 128/255 plus its pulse's extra on-time
    expect = 128 / 255 * dt + n_pulses * per_pulse * (1 - 128 / 255)
    assert on[0] == pytest.approx(expect, rel=0.005)


def test_pulse_off_reads_taps_at_the_pwm_phase(open_session, elf2):
    s = open_session(URL)
    s.run_frames(1)
    s.send(SetPulse(False))
    s.send(SetWatchdog(1000))
    s.wait_for(lambda: len(s.acks) >= 2, max_frames=3)
    assert [(a.command, a.value) for a in s.acks] == [("P", 0), ("W", 1000)]
    frames = s.run_frames(60, each=lambda f: SetDuties((128, 0)))[2:]
    assert not any(f.flags & Flags.PULSE for f in frames)
    # wire 2 at duty 0: no current, v2 sits at v1 (no drop across the wire)
    assert all(abs(f.taps[1][0] - f.taps[1][1]) <= 3 for f in frames)
    # wire 1 at duty 128: some samples fall on the on-phase (current flows), some on the off-phase
    drop = np.array([f.taps[0][0] - f.taps[0][1] for f in frames])
    on = drop > 100
    assert 0.2 < on.mean() < 0.8
    on_b = s.port.bench.on_time_s
    assert on_b[1] < 0.01  # no pulse heating of the idle wire


def test_three_wire_build_drives_oc1c(open_session):
    """The WIRES=3 build: three duties, wire 3 on D13 (OC1C), its taps on A8-A10
    (simavr 1.6 does not model ADC8..ADC15; the harness supplies them)."""
    s = open_session("avrsim://?wires=sma1,sma2,sma1&seed=1")
    s.send(HelloRequest())
    frames = s.run_frames(6, each=lambda f: SetDuties((10, 20, 200)))
    assert s.hellos[0].n_wires == 3 and s.hellos[0].pins["pwm"] == "11:12:13"
    assert all(len(f.taps) == 3 for f in frames) and frames[-1].duties == (10, 20, 200)
    m = s.port.bench.machine
    assert (m.level(0), m.level(1), m.level(2)) == (10, 20, 200)
    for k in range(3):  # every wire conducts during its pulse: a drop across wire and shunt
        v1, v2, v3 = frames[-1].taps[k]
        assert v1 > 1000 and v1 - v2 > 100 and v2 - v3 > 100, (k, frames[-1].taps[k])
    r = [1.1 * (t[0] - t[1]) / (t[1] - t[2]) for t in frames[-1].taps]
    assert r[2] == pytest.approx(r[0], rel=0.03)  # wires 1 and 3 are both sma1


def test_ide_default_serial_buffers_work_without_overrun(open_session, tmp_path):
    """Built as the Arduino IDE would (64-byte serial buffers, frames longer
    than the TX queue): no OVERRUN at 100 Hz, every D obeyed."""
    out = tmp_path / "ide"
    res = subprocess.run(
        ["make", "-C", str(firmware_dir()), "TX_BUFFER=64", "RX_BUFFER=64", f"OBJDIR={out}"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    s = open_session(f"{URL}&elf={out / 'smarig.elf'}")
    s.run_frames(2)
    s.send(SetRate(100))
    frames = s.run_frames(200, each=lambda f: SetDuties((f.seq % 200 + 10, 255)))[5:]
    assert not any(f.flags & (Flags.OVERRUN | Flags.CMD_ERROR) for f in frames)
    assert all(b.duties[0] == a.seq % 200 + 10 for a, b in zip(frames, frames[1:], strict=False))
    t = np.array([f.t_ms for f in frames], dtype=float)
    assert np.max(np.abs(np.diff(t) - 10)) <= 1
