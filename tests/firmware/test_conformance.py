"""Conformance: one scripted host session against avrsim:// (the real firmware)
and sim:// (the emulation) must give frames with the same fields, flags and timing."""

from __future__ import annotations

import numpy as np
import pytest
from fwsession import close, open_port

from smarig.protocol import HelloRequest, SetDuties, SetPulse, SetRate
from smarig.types import Flags

pytestmark = pytest.mark.firmware

QUERY = "?wires=sma1,sma2&ambient=24&seed=5"
R_SHUNT = 1.1


def _duty_schedule(seq: int) -> tuple[int, int]:
    return (255, 0) if seq % 40 < 20 else (0, 128)


def _script(s) -> dict:
    """The host session: returns what it saw, phase by phase.

    Mode changes are sent at 20 Hz: at 100 Hz a two-wire frame takes about
    8.5 ms of the 10 ms period on the wire, so a command sent after reading a
    frame reaches the real firmware just before the next tick, and a second
    command behind it just after (``sim://`` applies commands on write).
    """
    out: dict = {}
    s.send(HelloRequest())
    s.run_frames(2)
    out["hello"] = s.hellos[0]
    # A: 20 Hz closed loop, duties from a schedule
    out["A"] = s.run_frames(60, each=lambda f: SetDuties(_duty_schedule(f.seq)))
    # C: pulse off, duty 255 / 0 (deterministic MOSFET states)
    s.send(SetPulse(False))
    out["C"] = s.run_frames(30, each=lambda f: SetDuties((255, 0)))
    s.send(SetPulse(True))
    # B: 100 Hz, one D per frame
    s.send(SetRate(100))
    out["B"] = s.run_frames(150, each=lambda f: SetDuties(_duty_schedule(f.seq)))
    s.send(SetRate(20))
    s.run_frames(3)  # the rate change lands within a frame or two
    out["B2"] = s.run_frames(10, each=lambda f: SetDuties((30, 40)))
    # D: a rejected line, then silence until the watchdog trips, then a new D
    s.send(b"D,1,2*0000\n")
    out["D"] = s.run_frames(12)
    s.send(SetDuties((10, 20)))
    out["E"] = s.run_frames(3, each=lambda f: SetDuties((10, 20)))
    out["acks"] = [(a.command, a.value) for a in s.acks]
    out["errors"] = [e.code.value for e in s.errors]
    out["bad"] = s.reader.stats.bad_lines
    return out


@pytest.fixture(scope="module")
def both(elf2):
    runs = {}
    for scheme in ("avrsim", "sim"):
        s = open_port(f"{scheme}://{QUERY}")
        try:
            runs[scheme] = _script(s)
        finally:
            close(s)
    return runs


def _flags(frames, mask=~Flags.BOOT):
    return [int(f.flags & mask) for f in frames]


def _r_ohm(frames, k):
    r = [
        R_SHUNT * (f.taps[k][0] - f.taps[k][1]) / (f.taps[k][1] - f.taps[k][2])
        for f in frames
        if f.taps[k][1] - f.taps[k][2] > 20
    ]
    return float(np.mean(r))


def test_same_hello_and_answers(both):
    a, b = both["avrsim"], both["sim"]
    ha, hb = a["hello"], b["hello"]
    for key in (
        "protocol_version",
        "n_wires",
        "rate_hz",
        "watchdog_ms",
        "pulse",
        "pulse_us",
        "pins",
    ):
        assert getattr(ha, key) == getattr(hb, key), key
    assert a["acks"] == b["acks"] == [("P", 0), ("P", 1), ("R", 100), ("R", 20)]
    assert a["errors"] == b["errors"] == ["CRC"]
    assert a["bad"] == b["bad"] == 0


@pytest.mark.parametrize("phase", ["A", "B", "C", "B2", "D", "E"])
def test_same_fields_flags_and_duties(both, phase):
    fa, fb = both["avrsim"][phase], both["sim"][phase]
    assert len(fa) == len(fb)
    if phase == "B2":  # after the 100 -> 20 Hz change: from the first frame at 20 Hz on
        fa, fb = fa[1:], fb[1:]
    assert {len(f.taps) for f in fa} == {len(f.taps) for f in fb} == {2}
    assert [f.duties for f in fa] == [f.duties for f in fb]
    assert _flags(fa) == _flags(fb)
    da = np.diff([f.seq for f in fa])
    assert np.all(da == 1) and np.all(np.diff([f.seq for f in fb]) == 1)


@pytest.mark.parametrize(("phase", "hz"), [("A", 20), ("B", 100)])
def test_same_sample_period_within_one_percent(both, phase, hz):
    for scheme in ("avrsim", "sim"):
        frames = both[scheme][phase][3:]
        t = np.array([f.t_ms for f in frames], dtype=float)
        period = np.polyfit(np.arange(len(t)), t, 1)[0]
        assert abs(period - 1000 / hz) < 0.01 * 1000 / hz, scheme
        assert np.max(np.abs(np.diff(t) - 1000 / hz)) <= 1.0, scheme


def test_watchdog_trips_at_the_same_frame(both):
    first = {}
    for scheme in ("avrsim", "sim"):
        frames = both[scheme]["D"]
        first[scheme] = next(i for i, f in enumerate(frames) if f.flags & Flags.WATCHDOG)
        assert frames[0].flags & Flags.CMD_ERROR, scheme
    assert first["avrsim"] == first["sim"]


def test_same_readings_within_tolerance(both):
    """The same plant behind both: resistances within 1 %, displacement within 0.05 mm."""
    for phase in ("A", "B"):
        fa, fb = both["avrsim"][phase], both["sim"][phase]
        for k in (0, 1):
            assert _r_ohm(fa, k) == pytest.approx(_r_ohm(fb, k), rel=0.01)
        da = np.mean([f.disp for f in fa]) * 5 / 1023
        db = np.mean([f.disp for f in fb]) * 5 / 1023
        assert abs(da - db) < 0.05  # volts at the 1 mm/V sensor
    # pulse off at duty 255/0: wire 1 conducts, wire 2 does not, in both
    for scheme in ("avrsim", "sim"):
        frames = both[scheme]["C"][2:]
        assert all(f.taps[0][0] - f.taps[0][1] > 100 for f in frames), scheme
        assert all(abs(f.taps[1][0] - f.taps[1][1]) <= 3 for f in frames), scheme
