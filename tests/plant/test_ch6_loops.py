"""Item 4 of issue 2: the ch6 preset under the chapter's decaying triangular voltage."""

from __future__ import annotations

import numpy as np
import pytest

from smarig.plant import PRESETS, Rig
from smarig.plant.experiments import triangle_duration_s, triangle_volts

CH6 = PRESETS["ch6"]
PEAKS = [2.0, 1.85, 1.7, 1.6, 1.5, 1.4]  # six triangles, the largest at 2 V
SLOPE = 2 * sum(PEAKS) / 800.0  # about 800 s in all
DT = 0.05


def heating_curve(t):
    return 0.5 * (1 - np.cos(np.pi * np.clip((t - CH6.as_c) / (CH6.af_c - CH6.as_c), 0, 1)))


def expected_ms(t_i: float) -> float:
    """Eqs. 6-10..6-14 with the digest's numbers, written out independently of the model."""
    if 60.8 <= t_i <= 75.9:
        nt = (t_i - 60.8) / (75.9 - 60.8)
        p = 5.24 * nt**4 - 12.80 * nt**3 + 11.50 * nt**2 - 4.94 * nt + 1.00
        ms = 28.9 + p * (51.1 - 28.9)
    else:
        ms = -32.69 * heating_curve(t_i) + 60.47
    return max(ms, 28.0)


@pytest.fixture(scope="module")
def run():
    rig = Rig.from_presets(["ch6"], noise=False)
    assert rig.params.pretension_n == 2.75 and rig.wires[0].ambient_c == 22.0
    n = int(round(triangle_duration_s(PEAKS, SLOPE) / DT))
    t = np.arange(n) * DT
    v = np.array([triangle_volts(PEAKS, SLOPE, x) for x in t])
    temp, xi, disp = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        rig.step(DT, [v[i] / 5.0])
        tr = rig.truth()
        temp[i], xi[i], disp[i] = tr.temperature_c[0], tr.xi[0], tr.displacement_mm
    bounds = np.cumsum([0.0] + [2 * p / SLOPE for p in PEAKS])
    loops = []
    for k in range(len(PEAKS)):
        m = (t >= bounds[k]) & (t < bounds[k + 1])
        idx = np.nonzero(m)[0]
        i_pk = idx[np.argmax(temp[idx])]
        loops.append((idx, i_pk))
    return t, v, temp, xi, disp, loops


def test_simulated_temperature_near_the_chapter(run):
    t, v, temp, *_ = run
    assert 75.0 < temp.max() < 90.0  # chapter 6: about 85 °C peak at 2 V


def test_heating_branches_coincide(run):
    t, v, temp, xi, disp, loops = run
    ref_v, ref_d = None, None
    for idx, i_pk in loops:
        rise = idx[idx <= i_pk]
        engaged = rise[xi[rise] > xi[rise[0]] + 1e-6]
        # the model follows the major heating curve once it meets it
        np.testing.assert_allclose(xi[engaged], heating_curve(temp[engaged]), atol=1e-9)
        if ref_v is None:
            ref_v, ref_d = v[rise], disp[rise]
            continue
        # observable: displacement against voltage on the rising parts (same slope, same lag)
        sel = engaged[v[engaged] < v[i_pk] - 0.1]
        np.testing.assert_allclose(disp[sel], np.interp(v[sel], ref_v, ref_d), atol=0.03)


def test_cooling_branches_differ_and_loops_nest(run):
    t, v, temp, xi, disp, loops = run
    at_08 = []
    peaks = []
    for idx, i_pk in loops:
        fall = idx[idx > i_pk]
        order = np.argsort(v[fall])
        at_08.append(np.interp(0.8, v[fall][order], disp[fall][order]))
        peaks.append(disp[idx].max())
    assert np.all(np.diff(peaks) < 0)  # nested: each loop inside the previous
    spread = max(at_08) - min(at_08)
    assert spread > 0.15  # cooling branches differ at the same voltage


def test_martensite_start_per_eqs_6_13_and_6_14(run):
    t, v, temp, xi, disp, loops = run
    seen_poly = seen_614 = 0
    for idx, i_pk in loops:
        t_i = temp[i_pk]
        fall = idx[idx > i_pk]
        top = xi[fall].max()
        i_last_top = fall[np.nonzero(xi[fall] >= top - 1e-12)[0][-1]]
        ms_sim = temp[i_last_top]  # xi starts falling between this sample and the next
        assert ms_sim == pytest.approx(expected_ms(t_i), abs=0.3), f"loop peaking at {t_i:.1f} °C"
        if 60.8 <= t_i <= 75.9:
            seen_poly += 1
        else:
            seen_614 += 1
    assert seen_poly >= 3 and seen_614 >= 1


def test_increase_and_maintaining_stage(run):
    t, v, temp, xi, disp, loops = run
    checked = 0
    for idx, i_pk in loops:
        t_i = temp[i_pk]
        if not 61.5 <= t_i <= 75.0:
            continue
        fall = idx[idx > i_pk]
        top = xi[fall].max()
        assert top > xi[i_pk] + 0.05  # increase stage: xi keeps growing after the peak
        held = fall[np.abs(xi[fall] - top) < 1e-12]
        span = temp[held].max() - temp[held].min()
        assert span > 5.0, f"maintaining stage over {span:.1f} K only (peak {t_i:.1f} °C)"
        checked += 1
    assert checked >= 3
