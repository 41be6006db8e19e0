"""The Rig API the emulated firmware and the simavr harness call."""

from __future__ import annotations

import math

import pytest

from smarig.errors import PlantError
from smarig.plant import PRESETS, Rig, RigParams, RigTruth, preset
from smarig.plant.circuit import resistance_from_taps


def test_from_presets_and_constructor():
    rig = Rig.from_presets(["sma1", "sma2"], ambient_c=24.0, seed=1, noise=True)
    assert rig.n_wires == 2 and rig.t_s == 0.0
    assert [w.name for w in rig.wires] == ["sma1", "sma2"]
    rig2 = Rig([preset("sma1"), preset("sma2")], RigParams(), seed=0, noise=False)
    assert rig2.n_wires == 2
    cold = Rig.from_presets(["sma1"], ambient_c=None)
    assert cold.wires[0].ambient_c == PRESETS["sma1"].ambient_c
    warm = Rig.from_presets(["ch6"], ambient_c=30.0)
    assert warm.truth().temperature_c == (30.0,)
    assert warm.params.pretension_n == 2.75


def test_rest_state_truth():
    rig = Rig.from_presets(["sma1", "sma2"], noise=False)
    tr = rig.truth()
    assert isinstance(tr, RigTruth)
    assert tr.temperature_c == (24.0, 24.0)
    assert tr.xi == (0.0, 0.0)
    assert tr.displacement_mm == 0.0
    assert tr.force_n == pytest.approx(3.27)
    assert tr.r_ohm[0] == pytest.approx(PRESETS["sma1"].r_m_ohm, abs=1e-9)


def test_taps_follow_the_circuit_and_give_the_resistance():
    rig = Rig.from_presets(["sma1", "sma2"], noise=False)
    p = rig.params
    for k in range(2):
        r = rig.truth().r_ohm[k]
        v1, v2, v3 = rig.taps_volts(k, mosfet_on=True)
        i = p.supply_v / (r + p.r_shunt_ohm + p.r_ds_on_ohm)
        assert v1 == pytest.approx(5.0)
        assert v1 - v2 == pytest.approx(i * r)
        assert v3 == pytest.approx(i * p.r_ds_on_ohm)
        assert 1.7 < i < 2.1  # "limits the current to about 2 A"
        assert resistance_from_taps(p.r_shunt_ohm, v1, v2, v3) == pytest.approx(r, rel=1e-12)
        assert rig.taps_volts(k, mosfet_on=False) == (5.0, 5.0, 5.0)
    # from the counts, eq. 3-1 is within ADC resolution: half a count on v2 and on v3
    # moves it by up to 3 + 2 mohm
    c = [rig.adc(v) for v in rig.taps_volts(0, True)]
    assert c[0] == 1023
    r_counts = p.r_shunt_ohm * (c[0] - c[1]) / (c[1] - c[2])
    assert r_counts == pytest.approx(rig.truth().r_ohm[0], abs=0.005)


def test_adc_and_sensor_scales():
    rig = Rig.from_presets(["sma1", "sma2"], noise=False)
    assert rig.adc(0.0) == 0 and rig.adc(5.0) == 1023 and rig.adc(7.0) == 1023
    assert rig.adc(-1.0) == 0 and rig.adc(2.5) == 512
    p = rig.params
    assert rig.displacement_volts() == pytest.approx(p.laser_zero_v)
    assert rig.load_volts() == pytest.approx(p.load_zero_v + 3.27 / p.load_n_per_v)
    # -0.08 mm and +2 mm stay inside the 0..3 V window
    assert 0.0 < p.laser_zero_v - 0.08 / p.laser_mm_per_v
    assert p.laser_zero_v + 2.0 / p.laser_mm_per_v < p.laser_max_v <= 3.0


def test_heating_contracts_and_cooling_returns():
    rig = Rig.from_presets(["sma1", "sma2"], noise=False)
    v0 = rig.displacement_volts()
    r_cold = rig.truth().r_ohm[0]
    for _ in range(120):
        rig.step(0.05, [1.0, 0.0])
    hot = rig.truth()
    assert hot.xi[0] > 0.9 and hot.xi[1] == 0.0
    assert hot.displacement_mm > 0.7
    assert hot.force_n > 3.27 + 653.3 * 0.7e-3 * 0.9
    assert rig.displacement_volts() - v0 == pytest.approx(hot.displacement_mm, abs=1e-9)
    assert hot.r_ohm[0] < r_cold  # austenite reads lower (R_af below R_mf)
    for _ in range(int(200 / 0.05)):
        rig.step(0.05, [0.0, 0.0])
    cold = rig.truth()
    assert cold.xi[0] == 0.0
    # the wire is back at ambient but for the nodes next to its ends, whose clamps
    # (heat capacity, slow conduction to the frame) are still a little warm
    assert cold.temperature_c[0] == pytest.approx(24.0, abs=0.5)
    assert abs(cold.displacement_mm) < 1e-3


def test_small_and_large_steps_agree():
    fine = Rig.from_presets(["sma1"], noise=False)
    coarse = Rig.from_presets(["sma1"], noise=False)
    for k in range(400):
        d = [1.0] if k < 100 else [0.0]
        for _ in range(50):
            fine.step(0.001, d)
        coarse.step(0.05, d)
    assert fine.t_s == pytest.approx(coarse.t_s)
    a, b = fine.truth(), coarse.truth()
    assert a.temperature_c[0] == pytest.approx(b.temperature_c[0], abs=0.5)
    assert a.xi[0] == pytest.approx(b.xi[0], abs=0.02)
    big = Rig.from_presets(["sma1"], noise=False)
    big.step(1.0, [1.0])  # split into internal substeps
    ref = Rig.from_presets(["sma1"], noise=False)
    for _ in range(20):
        ref.step(0.05, [1.0])
    assert big.truth().temperature_c[0] == pytest.approx(ref.truth().temperature_c[0], rel=1e-9)


def test_bad_calls():
    rig = Rig.from_presets(["sma1", "sma2"])
    with pytest.raises(PlantError, match="expected 2 values"):
        rig.step(0.05, [1.0])
    with pytest.raises(PlantError, match="dt_s"):
        rig.step(0.0, [0.0, 0.0])
    with pytest.raises(PlantError, match="dt_s"):
        rig.step(math.nan, [0.0, 0.0])
    with pytest.raises(PlantError, match="numbers"):
        rig.step(0.05, [math.nan, 0.0])
    with pytest.raises(PlantError, match="k: expected 0..1"):
        rig.taps_volts(2, True)
    with pytest.raises(PlantError, match="at least one"):
        Rig([], RigParams())
    rig.step(0.05, [2.0, -1.0])  # clipped to [0, 1]
    assert rig.truth().temperature_c[0] > 24.0


def test_noise_is_seeded():
    a = Rig.from_presets(["sma1", "sma2"], seed=5)
    b = Rig.from_presets(["sma1", "sma2"], seed=5)
    c = Rig.from_presets(["sma1", "sma2"], seed=6)
    ra = [a.taps_volts(0, True) for _ in range(10)]
    assert ra == [b.taps_volts(0, True) for _ in range(10)]
    assert ra != [c.taps_volts(0, True) for _ in range(10)]
    quiet = Rig.from_presets(["sma1", "sma2"], noise=False)
    assert quiet.taps_volts(0, True) == quiet.taps_volts(0, True)


def test_pulse_split_equals_mean_duty():
    # The emulated firmware steps a sample as a 1.1 ms pulse at full power and the rest
    # at the commanded duty; the plant must give the same trace as the mean duty.
    split = Rig.from_presets(["sma1", "sma2"], noise=False)
    mean = Rig.from_presets(["sma1", "sma2"], noise=False)
    p, period = 0.0011, 0.05
    worst_d = worst_t = 0.0
    for k in range(int(120 / period)):
        d = [1.0, 0.0] if 5.0 <= k * period < 10.0 else [0.0, 0.0]
        split.step(p, [1.0, 1.0])
        split.step(period - p, d)
        mean.step(period, [(x * (period - p) + p) / period for x in d])
        a, b = split.truth(), mean.truth()
        worst_d = max(worst_d, abs(a.displacement_mm - b.displacement_mm))
        worst_t = max(
            worst_t, max(abs(x - y) for x, y in zip(a.temperature_c, b.temperature_c, strict=True))
        )
    assert worst_d < 0.005  # mm
    assert worst_t < 0.2  # K


def test_step_repeat_is_that_many_steps_to_the_last_bit():
    """Rig.step_repeat (the settle's compiled time loop) against the Python loop of step."""
    import numpy as np

    from smarig.plant import Rig

    a = Rig.from_presets(["sma1", "sma2"], seed=1)
    b = Rig.from_presets(["sma1", "sma2"], seed=1)
    for duties, n in (([0.022, 0.022], 400), ([1.0, 0.3], 37), ([0.0, 0.0], 1)):
        for _ in range(n):
            a.step(0.05, duties)
        b.step_repeat(0.05, duties, n)
        assert a.truth() == b.truth()
        assert np.array_equal(a._S, b._S) and np.array_equal(a._E, b._E) and a.t_s == b.t_s
    b.step_repeat(0.05, [0.5, 0.5], 0)  # no step
    assert a.truth() == b.truth()
