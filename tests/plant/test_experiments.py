"""Experiment helpers: firmware-like sampling, settling, the triangular input, bench callables."""

from __future__ import annotations

import numpy as np
import pytest

from smarig.errors import PlantError
from smarig.plant import Rig
from smarig.plant.bench import batch_wire_seconds_per_s, plant_speedup
from smarig.plant.experiments import (
    binary_cycle,
    run_schedule,
    settle,
    triangle_duration_s,
    triangle_volts,
)


def test_triangle():
    peaks, slope = [2.0, 1.0], 0.5
    assert triangle_duration_s(peaks, slope) == pytest.approx(12.0)
    assert triangle_volts(peaks, slope, 0.0) == 0.0
    assert triangle_volts(peaks, slope, 4.0) == pytest.approx(2.0)
    assert triangle_volts(peaks, slope, 6.0) == pytest.approx(1.0)
    assert triangle_volts(peaks, slope, 10.0) == pytest.approx(1.0)
    assert triangle_volts(peaks, slope, 13.0) == 0.0


def test_settle_reaches_the_pulse_steady_state():
    rig = Rig.from_presets(["sma1", "sma2"], noise=False)
    settle(rig, 90.0)
    t1 = rig.truth().temperature_c
    settle(rig, 90.0)
    t2 = rig.truth().temperature_c
    assert all(a > 24.0 + 4.0 for a in t1)  # 1.1 ms of full power per 50 ms sample
    # the wire settles in about a minute; its ends (clamps with minutes of time constant)
    # still creep, by a tenth of a kelvin of the wire's mean
    np.testing.assert_allclose(t1, t2, atol=0.3)
    assert rig.truth().xi == (0.0, 0.0)


def test_binary_cycle_trace():
    rig = Rig.from_presets(["sma1", "sma2"], seed=2)
    tr = binary_cycle(rig, 1, 3.0, pre_s=2.0, post_s=10.0, settle_s=0.0)
    assert tr.t_s[0] == 0.0 and tr.t_s[-1] == pytest.approx(15.0)
    assert np.all(tr.duty[(tr.t_s >= 2.0) & (tr.t_s < 4.999), 1] == 1.0)
    assert np.all(tr.duty[:, 0] == 0.0)
    assert tr.taps_counts.shape == (len(tr.t_s), 2, 3)
    assert np.all(tr.taps_counts[:, :, 0] >= 1020)
    # eq. 3-1 from the counts: single samples scatter by a few counts of noise and
    # quantisation (about 3 mohm per count), the mean error stays at ADC resolution
    err = np.abs(tr.r_meas_ohm - tr.r_ohm)
    assert np.nanmax(err) < 0.02
    assert np.nanmean(err) < 0.004
    # laser counts converted back to mm follow the true displacement within quantisation
    assert np.max(np.abs(tr.disp_mm - tr.true_disp_mm)) < 0.02
    assert np.median(tr.force_n[tr.t_s < 2.0]) == pytest.approx(3.27, abs=0.03)
    no_pulse = run_schedule(Rig.from_presets(["sma1"]), lambda t: [0.0], 1.0, pulse_s=0.0)
    assert np.all(np.isnan(no_pulse.r_meas_ohm))  # MOSFET off: no current, no resistance
    with pytest.raises(PlantError, match="pulse_s"):
        run_schedule(rig, lambda t: [0.0, 0.0], 1.0, pulse_s=0.06)
    with pytest.raises(PlantError, match="wire"):
        binary_cycle(rig, 2, 1.0)


def test_bench_callables_return_rates():
    assert plant_speedup(sim_s=2.0, repeats=1) > 0.0
    assert batch_wire_seconds_per_s(n_wires=10, sim_s=1.0, repeats=1) > 0.0
