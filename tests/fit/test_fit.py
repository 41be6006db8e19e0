"""The fit recovers known wires from synthetic runs and predicts runs it was not fitted on.

Fast tests free a few parameters on one 150 s binary run; the ``slow`` ones run
the default free set (two binary runs of sma1, the chapter 6 profile of ch6).
Tolerances are those of docs/fitting.md.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from fitcases import CH6_PEAKS, CH6_SLOPE, sma1_base, sma1_truth

from smarig.analysis.cycle import cycle_figures
from smarig.fit import fit, load_run, replay
from smarig.fit.space import get_value
from smarig.plant import preset

# docs/fitting.md, "Tolerances": what a fit of simulated runs recovers.
TOL = {
    "h0_w_m2k": ("rel", 0.05),
    "h_slope_w_m2k2": ("rel", 0.35),
    "latent_heat_j_kg": ("rel", 0.05),
    "as_c": ("abs", 1.0),
    "af_c": ("abs", 1.0),
    "ms_c": ("abs", 1.0),
    "mf_c": ("abs", 1.0),
    "q_c": ("abs", 3.0),
    "stroke_m": ("rel", 0.01),
    "alpha_m_per_k": ("rel", 0.05),
    "r_m_ohm": ("abs", 0.002),
    "r_a_ohm": ("abs", 0.002),
    "r_m_slope_ohm_k": ("abs", 5e-5),
    "r_a_slope_ohm_k": ("abs", 5e-5),
}


def assert_recovered(res, truth, names):
    for n in names:
        e = res.estimate(n)
        kind, tol = TOL[n]
        want = get_value(truth, n)
        err = abs(e.value - want) / (abs(want) if kind == "rel" else 1.0)
        assert err <= tol, f"{n}: fitted {e.value:.6g}, truth {want:.6g} (tolerance {kind} {tol})"
        assert e.determined and np.isfinite(e.sigma), n


def rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def test_recovers_a_few_parameters_from_one_binary_run(binary_run):
    data = load_run(binary_run(5.0))
    names = ["h0_w_m2k", "as_c", "af_c", "stroke_m", "r_m_ohm"]
    off = sma1_base()  # only the freed parameters start off the truth
    base = replace(sma1_truth(), **{n: getattr(off, n) for n in names})
    res = fit([data], base, names, n_starts=1)
    assert_recovered(res, sma1_truth(), names)
    assert res.runs[0].rms_disp_mm < 2.0 * data.sigma_disp_mm
    assert 0.5 < res.reduced_chi2 < 3.0


def test_a_parameter_the_run_cannot_see_is_fixed_with_a_warning(binary_run):
    # One full binary cycle: every loop peaks above Af, so eq. 6-14's slope q has no effect.
    data = load_run(binary_run(5.0))
    base = replace(sma1_truth(), as_c=sma1_truth().as_c + 2.0, q_c=-20.0)
    res = fit([data], base, ["as_c", "q_c"], n_starts=1)
    q = res.estimate("q_c")
    assert q.fixed and not q.determined and q.value == base.q_c and q.sigma == np.inf
    assert any(w.startswith("q_c:") for w in res.warnings)
    assert res.wire.q_c == base.q_c
    assert res.estimate("as_c").determined


def test_fitted_wire_predicts_a_longer_heating_time(binary_run):
    """Fit the default free set on 5 s heating; predict 7 s heating (overheating: longer T_cd)."""
    fitted = fit([load_run(binary_run(5.0))], sma1_base(), n_starts=1).wire
    other = load_run(binary_run(7.0, seed=5))
    pred = replay(fitted, other).disp_mm
    assert rmse(pred, other.disp_mm) < 0.03
    f_meas = cycle_figures(other.t_s, other.disp_mm, 5.0, 12.0)
    f_pred = cycle_figures(other.t_s, pred, 5.0, 12.0)
    assert f_pred.T_cd_s == pytest.approx(f_meas.T_cd_s, rel=0.15)
    assert f_pred.max_disp_mm == pytest.approx(f_meas.max_disp_mm, abs=0.03)


@pytest.mark.slow
def test_default_fit_of_two_binary_runs_recovers_sma1(binary_run):
    runs = [load_run(binary_run(5.0)), load_run(binary_run(3.0, seed=2))]
    base = sma1_base()
    res = fit(runs, base, n_starts=2)
    determined = [e.name for e in res.estimates if e.determined]
    # 3 s heating stops short of Af: the loop relation q is seen too
    assert {
        "h0_w_m2k",
        "latent_heat_j_kg",
        "as_c",
        "af_c",
        "ms_c",
        "mf_c",
        "q_c",
        "stroke_m",
    } <= set(determined)
    assert_recovered(res, sma1_truth(), determined)
    for heat_s, seed in ((4.0, 11), (7.0, 12)):
        other = load_run(binary_run(heat_s, seed=seed))
        pred = replay(res.wire, other).disp_mm
        assert rmse(pred, other.disp_mm) < 0.03
        f_meas = cycle_figures(other.t_s, other.disp_mm, 5.0, 5.0 + heat_s)
        f_pred = cycle_figures(other.t_s, pred, 5.0, 5.0 + heat_s)
        assert f_pred.T_cd_s == pytest.approx(f_meas.T_cd_s, rel=0.15)


def _loops(t, volts, disp):
    """Per triangle (split where the voltage returns to 0): peak displacement and the
    displacement at half the peak voltage on the way down (the cooling branch)."""
    zero = np.nonzero((volts[1:] <= 1e-9) & (volts[:-1] > 1e-9))[0]
    out, start = [], 0
    for z in zero:
        seg = slice(start, z + 1)
        v, d = volts[seg], disp[seg]
        ip = int(np.argmax(v))
        down = np.nonzero(v[ip:] <= 0.5 * v[ip])[0]
        out.append((float(d.max()), float(d[ip + int(down[0])])))
        start = z + 1
    return np.array(out)


@pytest.mark.slow
def test_ch6_profile_fit_reproduces_the_nested_loops(ch6_profile_run, tmp_path):
    """The chapter 6 decaying triangles (configs/profile_ch6.yaml), default free set, h0 10 % low.

    With the current ch6 preset the wire stays mostly contracted between these triangles
    (docs/fitting.md), so the loops are checked triangle by triangle, as measured."""
    from smarig.fit.synth import synth_run, triangles_duration_s, triangles_duty
    from smarig.plant import rig_preset

    truth = preset("ch6")
    data = load_run(ch6_profile_run)
    base = preset(
        "ch6",
        h0_w_m2k=150.0,
        as_c=52.0,
        af_c=78.0,
        ms_c=29.0,
        mf_c=23.0,
        stroke_m=truth.stroke_m * 0.95,
    )
    res = fit([data], base, n_starts=1)
    assert_recovered(res, truth, ["h0_w_m2k", "as_c", "af_c", "ms_c", "mf_c", "stroke_m"])
    # what this profile cannot identify is reported, not returned as precise numbers
    for e in res.estimates:
        if e.name in ("q_c", "ms_s_c", "ms_f_c") or e.name.startswith("increase_j"):
            assert e.fixed or not e.determined, e.name
    fit_d = replay(res.wire, data).disp_mm + res.runs[0].offset_mm
    assert rmse(fit_d, data.disp_mm) < 0.005
    meas, model = _loops(data.t_s, data.volts, data.disp_mm), _loops(data.t_s, data.volts, fit_d)
    assert len(meas) == len(CH6_PEAKS) and np.max(np.abs(meas - model)) < 0.01
    # a profile it was not fitted on: five faster triangles
    peaks, slope = (2.2, 1.9, 1.7, 1.6, 1.5), 0.03
    other = load_run(
        synth_run(
            tmp_path / "other",
            truth,
            rig_preset("ch6"),
            triangles_duty(peaks, slope),
            triangles_duration_s(peaks, slope) + 5,
            seed=9,
            preset_name="ch6",
        )
    )
    assert rmse(replay(res.wire, other).disp_mm, other.disp_mm) < 0.03


@pytest.mark.slow
def test_triangles_with_rests_identify_the_minor_loop_relations(tmp_path):
    """Peaks inside the chapter 6 polynomial range (T_i 60.8..75.9 °C) with 120 s at 0 V after
    each, so every loop starts from martensite: the minor-loop relations become visible."""
    from smarig.fit.synth import synth_run, triangles_duration_s, triangles_duty
    from smarig.plant import rig_preset

    truth = preset("ch6")
    peaks, slope, rest = (1.9, 1.75, 1.65, 1.55), CH6_SLOPE, 120.0
    data = load_run(
        synth_run(
            tmp_path / "run",
            truth,
            rig_preset("ch6"),
            triangles_duty(peaks, slope, rest_s=rest),
            triangles_duration_s(peaks, slope, rest_s=rest) + 5,
            seed=4,
            preset_name="ch6",
        )
    )
    base = preset(
        "ch6",
        as_c=52.0,
        af_c=78.0,
        ms_c=29.0,
        mf_c=23.0,
        ms_s_c=49.0,
        ms_f_c=30.0,
        increase_j=(0.0, 0.1, 0.25, 0.15, 0.0),
        stroke_m=truth.stroke_m * 0.95,
    )
    res = fit([data], base, n_starts=1)
    for n, tol in (
        ("ms_s_c", 1.5),
        ("ms_f_c", 1.0),
        ("increase_j[2]", 0.03),
        ("increase_j[3]", 0.03),
        ("as_c", 1.0),
        ("af_c", 1.0),
        ("ms_c", 1.0),
    ):
        e = res.estimate(n)
        assert e.determined and abs(e.value - get_value(truth, n)) <= tol, (n, e.value)
    # no loop peaks near NT = 0.15 (63 °C): that table point is reported, not invented
    assert not res.estimate("increase_j[1]").determined
    # a profile it was not fitted on, inside the range of peaks the fit saw
    peaks2, slope2, rest2 = (1.85, 1.7, 1.6), 0.03, 100.0
    other = load_run(
        synth_run(
            tmp_path / "other",
            truth,
            rig_preset("ch6"),
            triangles_duty(peaks2, slope2, rest_s=rest2),
            triangles_duration_s(peaks2, slope2, rest_s=rest2) + 5,
            seed=8,
            preset_name="ch6",
        )
    )
    assert rmse(replay(res.wire, other).disp_mm, other.disp_mm) < 0.03
