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


def test_the_hold_duty_is_capped_at_the_last_duty_that_held():
    # creep speeds 3 and 5 um/s at 17.4 and 15.3 counts: the line reaches 0 at 21.6, above
    # the last duty that held (19.8): 19.8 is kept
    h = _scan([(25.6, 0, 8, 0.1, True), (22.5, 8, 16, -0.1, True), (19.8, 16, 24, 0.2, True),
               (17.4, 24, 32, -3.0, False), (15.3, 32, 40, -5.0, False)])
    h._finish(40.0, [(17.4, 3.0), (15.3, 5.0)])
    assert h.held_duty == pytest.approx(19.8)
    assert h.result == "scanned"


def test_the_extrapolated_hold_duty_is_used_when_below_the_cap():
    # speeds 1 and 3 um/s at 17.4 and 15.3: zero speed at 18.45, below 19.8
    h = _scan([(19.8, 16, 24, 0.2, True), (17.4, 24, 32, -1.0, False),
               (15.3, 32, 40, -3.0, False)])
    h._finish(40.0, [(17.4, 1.0), (15.3, 3.0)])
    assert h.held_duty == pytest.approx(17.4 + 1.0 / (2.0 / 2.1), rel=1e-6)
