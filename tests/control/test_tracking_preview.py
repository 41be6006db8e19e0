"""The tracker's switching preview and its ambient-bias observer state, on a model plant.

The plant here is a second copy of the SMA1 model (the compiled kernel, no sim://, a few
seconds per test), so the controller's model is exact unless a test sets the plant's
ambient off from it. The benchmarks/tracking_floors.py runs judge the same mechanisms on
sim:// against a fitted model."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from smarig.control import references as R
from smarig.control.base import Sample
from smarig.control.tracking import ObserverGains, TrackingController, TrackingSettings, WireModel
from smarig.plant import rig_preset
from smarig.plant.params import SMA1

DT = 0.05
PULSE_S = 1.1e-3


def _settings(ref, **kw):
    kw.setdefault("observer", ObserverGains(ambient_tau_s=30.0))
    return TrackingSettings(reference=ref, model=SMA1, circuit=rig_preset("sma1"),
                            pulse_s=PULSE_S, settle_s=30.0, cool_s=0.0, **kw)


def _loop(st: TrackingSettings, plant_ambient_c: float = SMA1.ambient_c) -> dict:
    """Closed loop of the controller on a model plant; per-sample arrays."""
    ctl = TrackingController(st)
    plant = WireModel(replace(SMA1, ambient_c=plant_ambient_c), st.circuit, 0.0)
    pf = PULSE_S / DT
    for _ in range(int(st.settle_s / DT)):
        plant.advance(DT, pf)
    d0 = plant.disp_m()
    duty = 0
    rows = []
    for k in range(int(math.ceil(st.reference.end_s / DT))):
        t = k * DT
        if k:
            d = duty / 255
            plant.advance(DT, d + (1 - d) * pf)
        y = (plant.disp_m() - d0) * 1e3
        out = ctl.update(Sample(t, (math.nan,), (plant.r_ohm(),), y, 0.0, (duty,)))
        duty = out.duties[0]
        rows.append((t, y, st.reference(t), ctl.switch, duty, ctl.model.ambient_bias_k))
    a = np.array(rows)
    return {"t": a[:, 0], "y": a[:, 1], "ref": a[:, 2], "switch": a[:, 3], "duty": a[:, 4],
            "bias": a[:, 5]}


@pytest.fixture(scope="module")
def step_down():
    """0.5 mm, then 0.2 mm at 35 s (a reversal: the hold at 0.5 was reached rising),
    with the preview and without it."""
    ref = R.staircase(0, 1, 30.0, start_s=5.0, levels=[0.5, 0.2])
    return _loop(_settings(ref)), _loop(_settings(ref, lookahead_s=0.0)), ref


def test_the_reference_s_end_is_not_anticipated():
    # 0.3 mm held to the reference's end at 35 s (the heater goes off after it anyway)
    ref = R.step(0.3, 30.0, start_s=5.0)
    r = _loop(_settings(ref))
    assert not np.any(r["switch"][r["t"] > 6.0] != 0)  # (at 5 s: the step up itself)
    hold = (r["t"] > 20.0) & (r["t"] < ref.end_s)
    assert np.max(np.abs(r["y"][hold] - 0.3)) < 0.02


def test_the_heat_is_cut_before_a_step_down_so_the_wire_is_halfway_at_the_step(step_down):
    on, off, ref = step_down
    t_step = 35.0
    cut = on["t"][(on["switch"] < 0) & (on["t"] < t_step)]
    assert len(cut) and 1.0 < t_step - cut.min() < 10.0  # seconds ahead: free cooling's time
    assert np.all(on["duty"][(on["t"] >= cut.min()) & (on["t"] < t_step)] == 0)
    # the midpoint rule: halfway (0.35 mm) when the reference steps, within 0.05 mm
    y_at = np.interp(t_step, on["t"], on["y"])
    assert y_at == pytest.approx(0.35, abs=0.05)
    # without the preview the wire is still at the level when the reference steps
    assert np.interp(t_step, off["t"], off["y"]) > 0.45
    # the squared error over the step: the preview halves it at least
    w = (on["t"] > 25.0) & (on["t"] < 60.0)
    sse_on = np.sum((on["y"] - on["ref"])[w] ** 2)
    sse_off = np.sum((off["y"] - off["ref"])[w] ** 2)
    assert sse_on < 0.5 * sse_off, (sse_on, sse_off)
    # and the preview ends with the step: the inverse and the PI hold the new level
    later = (on["t"] > t_step + 15) & (on["t"] < 64.0)
    assert np.all(on["switch"][later] == 0)
    assert np.max(np.abs(on["y"][later] - 0.2)) < 0.03


def test_a_rise_after_a_fall_is_heated_for_ahead_a_same_direction_step_only_within_tol():
    # 0.45 (rising from 0), 0.25 (a fall), 0.45 (a rise after a fall: anticipated),
    # 0.6 (a second rise after a hold reached rising: not anticipated)
    ref = R.staircase(0, 1, 30.0, start_s=5.0, levels=[0.45, 0.25, 0.45, 0.6])
    r = _loop(_settings(ref))
    t, y, sw = r["t"], r["y"], r["switch"]
    before_rise = (t > 55.0) & (t < 65.0)
    assert np.any(sw[before_rise] > 0)  # full heat ahead of the rise at 65 s
    before_second = (t > 80.0) & (t < 95.0)
    assert not np.any(sw[before_second] == 1)  # no full heat: only to the band edge (+2)
    assert np.any(sw[before_second] == 2)
    # so the wire does not pass the 0.45 mm it holds before the reference moves on
    assert np.max(y[before_second]) < 0.45 + 0.03


def test_the_observer_estimates_an_ambient_3_k_off_from_the_recipe():
    # a slow sine on a plant 3 K warmer than the model's ambient
    ref = R.sine(0.4, 0.2, 100.0, 2, 5.0, -90, 10.0)
    warm = _loop(_settings(ref), plant_ambient_c=SMA1.ambient_c + 3.0)
    same = _loop(_settings(ref))
    late = warm["t"] > 120.0
    assert 1.5 < np.mean(warm["bias"][late]) < 4.5, np.mean(warm["bias"][late])
    assert abs(np.mean(same["bias"][late])) < 1.0
    # the estimate is bounded by observer.ambient_max_k
    fixed = _loop(_settings(ref, observer=replace(_settings(ref).observer, ambient_max_k=1.0)),
                  plant_ambient_c=SMA1.ambient_c + 3.0)
    assert np.max(np.abs(fixed["bias"])) <= 1.0 + 1e-9


def test_the_first_rise_is_heated_for_before_the_reference_starts():
    """Before the reference starts, the preview heats at full ahead of its first rise, so
    the wire is about halfway when the reference steps up; the PI starts with the
    reference. Without the preview the heating starts with the reference."""
    ref = R.step(0.4, 30.0, start_s=8.0)
    on, off = _loop(_settings(ref)), _loop(_settings(ref, lookahead_s=0.0))
    pre = on["t"] < ref.start_s
    heated = on["t"][pre & (on["duty"] == 255)]
    assert len(heated) and 0.5 < ref.start_s - heated.min() < 5.0
    assert np.all(on["switch"][pre & (on["duty"] == 255)] == 1)
    assert np.all(off["duty"][off["t"] < ref.start_s] == 0)
    assert np.interp(ref.start_s, on["t"], on["y"]) == pytest.approx(0.2, abs=0.07)
    # the squared error of the step, from the start: well under the one without
    w = (on["t"] >= ref.start_s) & (on["t"] < ref.start_s + 15.0)
    sse_on = np.sum((on["y"] - on["ref"])[w] ** 2)
    sse_off = np.sum((off["y"] - off["ref"])[w] ** 2)
    assert sse_on < 0.6 * sse_off, (sse_on, sse_off)
