"""The ch6 preset under the chapter's decaying triangular voltage."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from smarig.control.waveform import build
from smarig.plant import PRESETS, Rig
from smarig.plant.experiments import triangle_duration_s, triangle_volts

CH6 = PRESETS["ch6"]
PEAKS = [2.0, 1.85, 1.7, 1.6, 1.5, 1.4]  # six triangles, the largest at 2 V
SLOPE = 2 * sum(PEAKS) / 800.0  # about 800 s in all
DT = 0.05


def heating_curve(t):
    return 0.5 * (1 - np.cos(np.pi * np.clip((t - CH6.as_c) / (CH6.af_c - CH6.as_c), 0, 1)))


def expected_ms(t_i: float) -> float:
    """Eqs. 6-10..6-14 with the thesis's numbers, written out independently of the model."""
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


# ---------------------------------------------------------------- the recipe's inner reversals

RECIPE = Path(__file__).resolve().parents[2] / "configs" / "profile_ch6.yaml"


@pytest.fixture(scope="module")
def recipe_run():
    """configs/profile_ch6.yaml's whole waveform on the ch6 wire, PWM-quantised like the firmware."""
    r = yaml.safe_load(RECIPE.read_text())
    segs = r["controller"]["segments"]
    start = float(r["controller"]["start_s"])
    wave = build(segs, start_s=start)
    inner_start = build(segs[:1], start_s=start).end_s  # after the six triangles
    rig = Rig.from_presets(["ch6"], ambient_c=float(r["rig"]["ambient_c"]), noise=False)
    n = int(round(float(r["duration_s"]) / DT))
    t = np.arange(n) * DT
    v = np.array([round(wave(x) / 5.0 * 255) * 5.0 / 255 for x in t])
    temp, xi, disp = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        rig.step(DT, [v[i] / 5.0])
        tr = rig.truth()
        temp[i], xi[i], disp[i] = tr.temperature_c[0], tr.xi[0], tr.displacement_mm
    return t, v, temp, xi, disp, inner_start, segs


@pytest.mark.slow
def test_recipe_has_inner_reversals_between_the_chapters_voltages(recipe_run):
    t, v, temp, xi, disp, t0, segs = recipe_run
    targets = [float(s["to"]) for s in segs[1:]]
    peaks = targets[0:-1:2][:2] + [targets[6]]
    troughs = [targets[1], targets[3]]
    assert all(1.47 <= p <= 2.35 for p in peaks) and all(0.0 < x < 0.5 for x in troughs)
    inner = t >= t0
    # the voltage reverses inside the loop: at least 6 turning points before the final return
    dv = np.sign(np.diff(v[inner]))
    dv = dv[dv != 0]
    assert np.count_nonzero(np.diff(dv) != 0) >= 6


@pytest.mark.slow
def test_recipe_inner_loops_show_the_increase_stage(recipe_run):
    t, v, temp, xi, disp, t0, _ = recipe_run
    from scipy.signal import find_peaks

    pk, _ = find_peaks(np.where(t >= t0, temp, 0.0), prominence=3.0)
    grown = []
    for i in pk:
        if not 60.8 <= temp[i] <= 75.9:
            continue
        after = slice(i, i + int(200 / DT))
        grown.append((xi[after].max() - xi[i], disp[after].max() - disp[i]))
    # at least two loops peak in the polynomial range, and each keeps contracting after its
    # peak (the increase stage) by 0.1 of the stroke or more
    assert len(grown) >= 2
    assert all(dxi > 0.1 and dd > 0.09 for dxi, dd in grown), grown


@pytest.mark.slow
def test_recipe_partial_returns_and_return_point_memory(recipe_run):
    t, v, temp, xi, disp, t0, segs = recipe_run
    ends = [build(segs[: k + 1], start_s=5.0).end_s for k in range(len(segs))]
    i_at = [int(round(e / DT)) - 1 for e in ends]
    # troughs at 0.15 and 0.2 V: part of the wire transformed back, not all of it
    for k in (2, 4):
        assert 0.05 < xi[i_at[k]] < 0.9 * xi[i_at[k - 1] : i_at[k]].max()
    # reheating 0.2 -> 0.6 V inside the cooling branch does not reach the heating curve:
    # the fraction never rises; cooling on to 0 V then completes the same branch
    seg = slice(i_at[4], i_at[5])
    assert np.max(np.diff(xi[seg])) <= 1e-12
    assert heating_curve(temp[seg]).max() < xi[seg].min()
    assert xi[i_at[6]] < 0.05
