"""The host watchdog of the real firmware, and the AVR hardware watchdog being armed."""

from __future__ import annotations

import subprocess

import pytest

from smarig.protocol import HelloRequest, SetDuties, SetRate, SetWatchdog
from smarig.types import Flags

pytestmark = pytest.mark.firmware

URL = "avrsim://?wires=sma1,sma2&ambient=24&seed=3"
WDTCSR = 0x60
WDE = 1 << 3


@pytest.mark.parametrize("timeout_ms", [300, 120])
def test_silent_host_zeroes_duties_within_one_sample(open_session, timeout_ms):
    s = open_session(URL)
    s.run_frames(1)
    if timeout_ms != 300:
        s.send(SetWatchdog(timeout_ms))
    bench = s.port.bench
    s.run_frames(20, each=lambda f: SetDuties((230, 140)))
    assert s.frames[-1].duties == (230, 140) and not s.frames[-1].flags & Flags.WATCHDOG
    t_last_cmd_ms = s.port.device_time_s * 1000  # the host goes silent now
    on_before = list(bench.on_time_s)
    frames = s.run_frames(40)
    tripped = [f for f in frames if f.flags & Flags.WATCHDOG]
    first = tripped[0]
    i = frames.index(first)
    # duties held until the timeout, zero from the first tick past it
    assert all(f.duties == (230, 140) for f in frames[:i])
    assert all(f.duties == (0, 0) for f in frames[i:])
    assert all(f.flags & Flags.WATCHDOG for f in frames[i:])
    lag = first.t_ms - t_last_cmd_ms
    assert timeout_ms - 2 <= lag <= timeout_ms + 50 + 2  # within one sample of the timeout
    # after the trip only the measurement pulses heat: about 1 ms per wire per sample
    s.run_frames(1)
    on_after = [a - b for a, b in zip(bench.on_time_s, on_before, strict=True)]
    held_s = (first.t_ms - t_last_cmd_ms) / 1000  # PWM 230 until the trip
    pulses_s = 41 * 1.2e-3  # at most 1.2 ms of measurement pulse per frame
    assert 230 / 255 * held_s * 0.9 < on_after[0] < 230 / 255 * (held_s + 0.003) + pulses_s
    assert (bench.machine.level(0), bench.machine.level(1)) == (0, 0)


def test_heating_resumes_only_on_a_new_valid_d(open_session):
    s = open_session(URL)
    s.run_frames(1)
    s.run_frames(5, each=lambda f: SetDuties((255, 0)))
    s.wait_for(lambda: s.frames[-1].flags & Flags.WATCHDOG, max_frames=10)
    # other valid commands feed the watchdog but do not restore heating
    s.send(SetRate(20))
    s.send(HelloRequest())
    s.send(b"D,255,0*0000\n")  # a D with a bad checksum is not a valid D
    frames = s.run_frames(10)
    assert all(f.duties == (0, 0) and f.flags & Flags.WATCHDOG for f in frames)
    assert s.errors and s.errors[-1].code.value == "CRC"
    s.send(SetDuties((40, 50)))
    frames = s.run_frames(3, each=lambda f: SetDuties((40, 50)))
    assert frames[-1].duties == (40, 50) and not frames[-1].flags & Flags.WATCHDOG
    assert not any(f.flags & Flags.BOOT for f in s.frames[1:])


def test_hardware_watchdog_is_armed_and_never_fires(open_session):
    s = open_session(URL)
    frames = s.run_frames(60, each=lambda f: SetDuties((f.seq % 256, 10)))
    assert s.port.bench.machine.peek(WDTCSR) & WDE, "AVR watchdog (WDE) enabled"
    assert [f.seq for f in frames] == list(range(60))
    assert not any(f.flags & Flags.BOOT for f in frames[1:])


def _symbol_address(elf, name: str) -> int:
    out = subprocess.run(["avr-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == name:
            return int(parts[0], 16)
    raise AssertionError(f"{name} not in {elf}")


def test_hardware_watchdog_turns_a_hung_heater_off(open_session, elf2):
    """A firmware hang with a heater on (planted: the sample-clock interrupt
    spins forever) is ended by the AVR watchdog's reset within about 1 s."""
    s = open_session(URL + f"&elf={elf2}")
    s.run_frames(3, each=lambda f: SetDuties((255, 128)))
    m = s.port.bench.machine
    isr = _symbol_address(elf2, "__vector_47")  # TIMER5_COMPA, the sample clock
    m.poke_flash(isr, 0xCFFF)  # rjmp .-2: spin with interrupts disabled
    bench = s.port.bench
    bench.advance(0.2)
    assert m.level(0) == 255, "hung with the heater on"
    n_frames = m.tx_total
    bench.advance(0.7)
    assert m.level(0) == 255, "the reset comes about 1 s after the last wdt_reset (WDTO_1S)"
    bench.advance(0.25)
    assert (m.level(0), m.level(1)) == (0, 0), "the watchdog reset turned the heaters off"
    bench.advance(1.0)
    assert (m.level(0), m.level(1)) == (0, 0)
    assert m.tx_total == n_frames, "no frames while hung"
