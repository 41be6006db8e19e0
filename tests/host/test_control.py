import math

import pytest

from smarig.control import (
    BinaryController,
    BinaryPlan,
    PIGains,
    PILoop,
    ProfileController,
    Sample,
    volts_to_duty,
)
from smarig.control.waveform import build


def sample(t, r=(1.5,), disp=0.0):
    return Sample(t, r, r, disp, 3.0, (0,) * len(r))


def test_binary_single_pulse_timing():
    c = BinaryController((BinaryPlan(heat_start_s=5.0, heat_s=5.0),))
    ts = [i * 0.05 for i in range(400)]
    duties = [c.update(sample(t)).duties[0] for t in ts]
    on = [t for t, d in zip(ts, duties, strict=True) if d]
    assert on[0] == pytest.approx(5.0) and on[-1] == pytest.approx(9.95)
    assert set(duties) == {0, 255}
    kinds = [(e["kind"], round(e["t_s"], 2)) for e in c.events()]
    assert kinds == [("heat_on", 5.0), ("heat_off", 10.0)]


def test_binary_repeated_cycles_and_states():
    plan = BinaryPlan(heat_start_s=1.0, heat_s=2.0, volts=2.5, period_s=10.0, cycles=3)
    c = BinaryController((plan, None))
    assert c.update(sample(0.5, (1.5, 1.5))).states == ("wait", "off")
    out = c.update(sample(11.5, (1.5, 1.5)))
    assert out.duties == (volts_to_duty(2.5), 0) and out.states[0] == "heating"
    assert c.update(sample(13.5, (1.5, 1.5))).states[0] == "cooling"
    assert c.update(sample(21.5, (1.5, 1.5))).duties[0] > 0  # third pulse
    assert c.update(sample(31.5, (1.5, 1.5))).duties[0] == 0  # no fourth
    assert plan.end_s == pytest.approx(23.0)


def test_volts_to_duty_eq_4_7():
    assert volts_to_duty(5.0) == 255
    assert volts_to_duty(2.0) == round(2.0 / 5 * 255)
    assert volts_to_duty(-1) == 0 and volts_to_duty(9) == 255


def test_pi_resistance_direction_and_clamp():
    loop = PILoop(PIGains(kp=4000, ki=0.0), direction=-1)
    # R above its reference -> heat more
    assert loop.update(1.470, 1.480, 0.05) == pytest.approx(40.0)
    assert loop.update(1.470, 1.460, 0.05) == 0.0
    assert loop.update(1.0, 2.0, 0.05) == 255


def test_pi_bumpless_handover():
    loop = PILoop(PIGains(kp=1000, ki=200), direction=1)
    loop.start(reference=0.8, measurement=0.78, current_output=130.0)
    # same error on the first update: output continues from 130 (+ one integral step)
    out = loop.update(0.8, 0.78, 0.05)
    assert out == pytest.approx(130.0 + 200 * 0.02 * 0.05, abs=1e-9)


def test_pi_anti_windup_integral_stops_at_saturation():
    loop = PILoop(PIGains(kp=100, ki=1000), direction=1)
    for _ in range(200):
        loop.update(10.0, 0.0, 0.05)  # huge error, saturated high
    assert loop.integral <= 255 + 1e-9
    # once the error reverses, output leaves saturation within a few samples
    outs = [loop.update(0.0, 1.0, 0.05) for _ in range(5)]
    assert outs[-1] < 255


def test_waveform_triangles_and_square():
    w = build([{"kind": "triangles", "peaks": [2.0, 1.0], "trough": 0.0, "slope_per_s": 0.5}])
    assert w(4.0) == pytest.approx(2.0) and w(8.0) == pytest.approx(0.0)
    assert w(10.0) == pytest.approx(1.0) and w.end_s == pytest.approx(12.0)
    sq = build([{"kind": "square", "high": 1.4, "low": 0.0, "period_s": 20, "cycles": 2}], start_s=5)
    assert sq(4.9) == 0.0 and sq(5.1) == 1.4 and sq(15.1) == 0.0 and sq(25.5) == 1.4
    assert sq.end_s == pytest.approx(45.0)


def test_profile_controller_follows_waveform():
    w = build([{"kind": "ramp", "to": 5.0, "duration_s": 10.0}])
    c = ProfileController((w,))
    assert c.update(sample(5.0)).duties == (volts_to_duty(2.5),)
    assert math.isclose(c.update(sample(20.0)).duties[0], 255)
