"""The commissioning controllers on scripted samples (pure, no rig)."""

from __future__ import annotations

import math

import pytest

from smarig.commission.controllers import CoolToFlatTail, HoldScan, TailRules
from smarig.control import BinaryController, BinaryPlan, Sample


def _sample(t, disp, r=1.5, n=2):
    return Sample(t, (r,) * n, (r,) * n, disp, 3.0, (0,) * n)


def test_a_pulse_run_ends_once_the_tail_is_flat_and_back_down():
    inner = BinaryController((BinaryPlan(heat_start_s=5.0, heat_s=2.0), None))
    c = CoolToFlatTail(inner, 0, 7.0, TailRules(min_cool_s=5, flat_s=5, flat_mm=0.01))
    done_at = None
    for i in range(0, 2400):
        t = i * 0.05
        # rises 0.8 mm while heating, then falls back exponentially (tau 8 s)
        d = 0.0 if t < 5 else (0.8 * min(1.0, (t - 5) / 2) if t < 7 else 0.8 * math.exp(-(t - 7) / 8))
        out = c.update(_sample(t, d))
        if 5 <= t < 7:
            assert out.duties[0] == 255 and out.duties[1] == 0
        if out.done:
            done_at = t
            break
    assert done_at is not None
    # back below 5 % of the peak (t > 7 + 8 ln 20 = 31 s) and flat within 0.01 mm over 5 s
    assert done_at > 7 + 8 * math.log(20)
    assert out.duties == (0, 0) and out.state == "cooled"
    assert [e["kind"] for e in c.events()] == ["heat_on", "heat_off", "cooled"]


def test_a_wire_that_never_cools_ends_at_max_cool_s():
    inner = BinaryController((BinaryPlan(heat_start_s=1.0, heat_s=1.0),))
    c = CoolToFlatTail(inner, 0, 2.0, TailRules(max_cool_s=20))
    for i in range(2000):
        t = i * 0.05
        out = c.update(Sample(t, (1.5,), (1.5,), 0.5 + 0.01 * t, 3.0, (0,)))
        if out.done:
            break
    assert out.state == "cool_timeout" and t == pytest.approx(22.0, abs=0.06)


def _scan(steps, catch=30.0):
    h = HoldScan(1, 0, r_as=1.53, r_af=1.47, r_ms=1.46, heat_s=5.0)
    h.catch_duty = catch
    h.steps = steps
    return h


def test_the_scan_repeats_the_first_creeping_duty_then_reads_the_line_off_two_steps():
    h = _scan([], catch=25.0)
    h.duty = 25.0
    slopes = iter([-0.5, 0.1, 0.2, -2.0, -3.0, -5.0])  # first step: the catch's settling
    h._slope_um_s = lambda t: next(slopes)
    duties = []
    for k in range(6):
        duties.append(h.duty)
        h._next_step(8.0 * (k + 1))
        if h.state == "cooling":
            break
    d1 = 25.0 * 0.88**3
    assert duties == pytest.approx([25.0, 22.0, 19.36, d1, d1, d1 * 0.88])
    # speeds 3 um/s at d1 and 5 um/s at 0.88 d1: zero speed at d1 + 3 / k
    k = 2.0 / (d1 - 0.88 * d1)
    assert h.held_duty == pytest.approx(d1 + 3.0 / k)
    assert h.result == "scanned"


def test_the_hold_duty_is_clamped_to_the_catchs_balance():
    h = _scan([], catch=20.0)
    h._finish(40.0, [(17.4, 3.0), (15.3, 3.1)])  # nearly flat speeds: the line runs far up
    assert h.held_duty == pytest.approx(20.0)
