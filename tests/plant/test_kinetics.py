"""Modified Liang-Rogers kinetics (eqs. 6-4 to 6-15) and the reversal choices."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smarig.plant import PRESETS
from smarig.plant.kinetics import PhaseState, loop_increase, loop_ms, xi_heating

CH6 = PRESETS["ch6"]
SMA1 = PRESETS["sma1"]


def sweep(state: PhaseState, temps) -> np.ndarray:
    return np.array([state.update(float(t)) for t in temps])


def cos_branch(t, lo, hi):
    x = np.clip((np.asarray(t) - lo) / (hi - lo), 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * x))


def test_heating_follows_eq_6_4():
    s = PhaseState(CH6, 22.0)
    temps = np.linspace(22.0, 90.0, 300)
    xi = sweep(s, temps)
    np.testing.assert_allclose(xi, cos_branch(temps, 50.2, 80.1), atol=1e-12)


def test_full_cooling_follows_eq_6_5_with_ms():
    s = PhaseState(CH6, 22.0)
    sweep(s, np.linspace(22.0, 90.0, 100))  # above Af: xi_h(T_i) = 1, eq. 6-14 gives q + e
    down = np.linspace(90.0, 22.0, 400)
    xi = sweep(s, down)
    # q + e = 27.78 °C; the branch start is never below the major Ms (28 °C), so it uses 28
    ms = max(CH6.q_c + CH6.e_c, CH6.ms_c)
    np.testing.assert_allclose(xi, cos_branch(down, 22.0, ms), atol=1e-12)


def test_polynomial_ms_matches_the_thesis_checks():
    # "the polynomial gives MS_2 = 39.4, MS_3 = 31.7, MS_4 = 29.8 °C"
    for t_i, ms in [(63.1, 39.4), (68.5, 31.7), (71.5, 29.8)]:
        assert loop_ms(CH6, t_i) == pytest.approx(ms, abs=0.06)
    assert loop_ms(CH6, 60.8) == pytest.approx(51.1)
    assert loop_ms(CH6, 75.9) == pytest.approx(28.9, abs=1e-9)
    # outside the range: eq. 6-14
    assert loop_ms(CH6, 55.0) == pytest.approx(-32.69 * xi_heating(CH6, 55.0) + 60.47)
    assert loop_ms(SMA1, 70.0) == pytest.approx(SMA1.q_c * xi_heating(SMA1, 70.0) + SMA1.e_c)
    assert xi_heating(CH6, 63.1) == pytest.approx(0.39, abs=0.005)


def test_increase_stage_points_of_the_table():
    for t_i, t_ii, j in [(63.1, 61.2, 0.16), (68.5, 59.1, 0.19), (71.5, 65.2, 0.10)]:
        jj, drop = loop_increase(CH6, t_i)
        assert jj == pytest.approx(j, abs=1e-9)
        assert t_i - drop == pytest.approx(t_ii, abs=1e-9)
    assert loop_increase(CH6, 80.0) == (0.0, 0.0)
    assert loop_increase(SMA1, 70.0) == (0.0, 0.0)


def test_minor_loop_increase_maintain_decrease():
    s = PhaseState(CH6, 22.0)
    sweep(s, np.linspace(22.0, 68.5, 200))
    xi_peak = s.xi
    assert xi_peak == pytest.approx(xi_heating(CH6, 68.5))
    down = np.linspace(68.5, 22.0, 2000)
    xi = sweep(s, down)
    j, drop = loop_increase(CH6, 68.5)
    ms = loop_ms(CH6, 68.5)
    inc = down >= 68.5 - drop
    np.testing.assert_allclose(xi[inc], xi_peak + j * (68.5 - down[inc]) / drop, atol=1e-12)
    maintain = (down < 68.5 - drop) & (down >= ms)
    np.testing.assert_allclose(xi[maintain], xi_peak + j, atol=1e-12)
    dec = down < ms
    np.testing.assert_allclose(xi[dec], (xi_peak + j) * cos_branch(down[dec], 22.0, ms), atol=1e-12)


def test_reversal_mid_cooling_is_continuous_and_rejoins_heating_curve():
    s = PhaseState(SMA1, 24.0)
    sweep(s, np.linspace(24, 100, 200))
    sweep(s, np.linspace(100, 50, 200))
    xi_mid = s.xi
    assert 0.2 < xi_mid < 0.9
    up = np.linspace(50, 100, 500)
    xi = sweep(s, up)
    assert np.all(np.abs(np.diff(np.r_[xi_mid, xi])) < 0.02)
    flat = cos_branch(up, SMA1.as_c, SMA1.af_c) < xi_mid
    np.testing.assert_allclose(xi[flat], xi_mid, atol=1e-12)  # waits for the heating curve
    np.testing.assert_allclose(xi[~flat], cos_branch(up[~flat], SMA1.as_c, SMA1.af_c), atol=1e-12)


def test_return_point_memory_after_small_reheat():
    a = PhaseState(SMA1, 24.0)
    b = PhaseState(SMA1, 24.0)
    for s in (a, b):
        sweep(s, np.linspace(24, 100, 100))
    sweep(a, np.linspace(100, 30, 300))
    sweep(b, np.linspace(100, 50, 200))
    sweep(b, np.linspace(50, 55, 20))  # a small reheat that does not reach the heating curve
    down = np.linspace(55, 30, 200)
    xb = sweep(b, down)
    ref = PhaseState(SMA1, 24.0)
    sweep(ref, np.linspace(24, 100, 100))
    sweep(ref, np.linspace(100, 55, 200))
    xr = sweep(ref, down)
    # flat back down to the reversal point, then the same branch as an uninterrupted cooling
    above = down > 50.0
    np.testing.assert_allclose(xb[above], xb[0], atol=1e-12)
    np.testing.assert_allclose(xb[~above], xr[~above], atol=1e-12)
    assert a.xi == pytest.approx(xb[-1], abs=1e-12)


def test_small_peak_starts_cooling_at_once_without_jump():
    # Eq. 6-14 puts MS_i near e for a small peak, above the peak itself: the cosine stage
    # starts at the peak (MS_eff = T_i), so xi is continuous.
    s = PhaseState(SMA1, 24.0)
    t_i = SMA1.as_c + 2.0
    sweep(s, np.linspace(24, t_i, 100))
    assert loop_ms(SMA1, t_i) > t_i
    x0 = s.xi
    xi = sweep(s, np.linspace(t_i, 24, 400))
    assert abs(xi[0] - x0) < 1e-3 and np.all(np.diff(xi) <= 1e-15)
    assert xi[-1] == 0.0


def test_fraction_stays_in_envelope_under_random_walk():
    rng = np.random.default_rng(3)
    s = PhaseState(CH6, 22.0)
    t = 22.0
    for _ in range(20000):
        t = min(max(t + rng.normal(0, 1.0), 15.0), 95.0)
        xi = s.update(t)
        assert 0.0 <= xi <= 1.0
        assert xi >= cos_branch(t, CH6.as_c, CH6.af_c) - 1e-12
        assert xi <= cos_branch(t, CH6.mf_c, CH6.ms_c) + 1e-12
    assert math.isfinite(s.xi)
