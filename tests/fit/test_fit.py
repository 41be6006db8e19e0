"""The fit recovers known wires from synthetic runs and predicts runs it was not fitted on.

Fast tests free a few parameters on one 150 s binary run, or the default set on
three of the chapter 6 recipe's triangles (configs/profile_ch6.yaml's slope, pulse
off); the ``slow`` ones run the default free set on two binary runs of sma1 and on
the full recipe. Tolerances are those of docs/fitting.md.
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from fitcases import CH6_PEAKS, ch6_base, sma1_base, sma1_truth

from smarig.analysis.cycle import cycle_figures
from smarig.fit import fit, load_run, replay
from smarig.fit.loops import heating_spread, triangle_loops
from smarig.fit.space import get_value
from smarig.plant import preset
from smarig.plant.kinetics import loop_increase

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
    # minor-loop relations, on the chapter 6 recipe (configs/profile_ch6.yaml)
    "ms_s_c": ("abs", 0.5),
    "ms_f_c": ("abs", 0.2),
    "increase_j[1]": ("abs", 0.01),
    "increase_j[2]": ("abs", 0.01),
    "increase_j[3]": ("abs", 0.01),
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


def test_a_fitted_q_with_e_tied_to_it_says_what_it_stands_for(binary_run):
    # A 3 s pulse peaks below Af: its loop's MS_i (eq. 6-14) pins q given e's tie to it.
    # The fit reports q "determined" and says that it is so only through the tie.
    data = load_run(binary_run(3.0))
    res = fit([data], replace(sma1_truth(), q_c=-20.0), ["q_c"], n_starts=1)
    assert res.estimate("q_c").determined
    assert any(w.startswith("q_c: fitted with e_c tied to it") for w in res.warnings), res.warnings
    res = fit([data], replace(sma1_truth(), q_c=-20.0), ["q_c", "e_c"], n_starts=1)
    assert not any("e_c tied" in w for w in res.warnings), res.warnings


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


# The chapter 6 figure (configs/profile_ch6.yaml): tolerances over the two runs below
# (three triangles, seed 5; the recipe, seed 7); the figures they bound are measured in
# docs/fitting.md, "The nested loops". The displacement's ADC step is 4.89 µm.
ADC_MM = 5.0 / 1023
HEATING_SPREAD_FIT_MM = 0.005  # fitted model: spread of the heating branches
HEATING_SPREAD_MEAS_MM = 3 * ADC_MM  # recorded: the same, within 3 ADC steps
CLOSE_MM = 0.025  # |end - start| and end of each loop (the first loop starts cold)
COOL_ORDER_SLACK_MM = 0.003  # higher peak's cooling branch below the lower one's
COOL_GAP_MM = 0.05  # partial loops: gap to the next higher peak
INCREASE_SMALL_MM = 0.1  # small peaks: the increase stage
FIT_VS_MEAS_RMS_MM, FIT_VS_MEAS_MAX_MM = 0.004, 3 * ADC_MM  # fitted against recorded


def _branch_diffs(a, b):
    return np.array(
        [a.heating[k] - b.heating[k] for k in a.heating if k in b.heating]
        + [a.cooling[k] - b.cooling[k] for k in a.cooling if k in b.cooling]
    )


def assert_chapter_figure(meas_loops, fit_loops, n_loops, small_peaks):
    """The chapter 6 figure on the fitted model, and the fitted loops against the recorded ones.

    ``small_peaks``: how many of the last loops peak low enough for a large increase stage."""
    assert len(meas_loops) == len(fit_loops) == n_loops
    for loops, spread in ((fit_loops, HEATING_SPREAD_FIT_MM), (meas_loops, HEATING_SPREAD_MEAS_MM)):
        floor = max(lp.d_start_mm for lp in loops) + 0.02
        # heating branches coincide (eq. 6-6) above the residual austenite of each start
        for a, b in itertools.combinations(loops, 2):
            assert heating_spread(a, b, floor) < spread, (a.peak_v, b.peak_v)
        # each loop closes near its start, near 0 mm
        for lp in loops:
            assert abs(lp.d_end_mm - lp.d_start_mm) < CLOSE_MM and lp.d_end_mm < CLOSE_MM, lp
    major = fit_loops[0].d_max_mm
    for a, b in itertools.pairwise(fit_loops):
        assert a.peak_v > b.peak_v
        diff = np.array([a.cooling[k] - b.cooling[k] for k in a.cooling if k in b.cooling])
        # cooling branches in the order of the peaks: a higher peak's lies above ...
        assert diff.min() > -COOL_ORDER_SLACK_MM, (a.peak_v, b.peak_v)
        # ... and clearly so once the lower loop is partial (its own MS_i, eq. 6-13)
        if b.d_max_mm < 0.97 * major:
            assert diff.max() > COOL_GAP_MM, (a.peak_v, b.peak_v)
    # the increase stage after the small peaks (eqs. 6-7, 6-8); none after a full loop
    for lp in fit_loops[-small_peaks:]:
        assert lp.increase_mm > INCREASE_SMALL_MM, lp
    assert fit_loops[0].increase_mm < 0.002
    # fitted against recorded, loop by loop
    for m, f in zip(meas_loops, fit_loops, strict=True):
        dd = _branch_diffs(m, f)
        assert (
            np.sqrt(np.mean(dd**2)) < FIT_VS_MEAS_RMS_MM and np.abs(dd).max() < FIT_VS_MEAS_MAX_MM
        )
        assert abs(m.increase_mm - f.increase_mm) < 3 * ADC_MM
        assert abs(m.d_end_mm - f.d_end_mm) < 2 * ADC_MM


def _loop_peaks_c(truth, data):
    """The true wire's peak temperature of each triangle (for the increase-stage check)."""
    rp = replay(truth, data, full=True)
    return [
        float(rp.temperature_c[(data.t_s >= lp.t0_s) & (data.t_s <= lp.t1_s)].max())
        for lp in triangle_loops(data.t_s, data.duty_pwm, rp.disp_mm)
    ]


@pytest.mark.slow
def test_ch6_recipe_slope_fit_reproduces_the_nested_loops(ch6_short_run):
    """Three of configs/profile_ch6.yaml's triangles (2.35, 1.822, 1.47 V) at its slope and with
    its pulse off; default free set from a base with every free parameter off the truth."""
    truth = preset("ch6")
    data = load_run(ch6_short_run)
    res = fit([data], ch6_base(), n_starts=1)
    assert_recovered(res, truth, ["h0_w_m2k", "as_c", "af_c", "ms_c", "mf_c", "stroke_m"])
    assert_recovered(res, truth, ["ms_s_c", "ms_f_c", "increase_j[3]"])
    # one loop between the table points NT 0.15 and 0.51: only their interpolated j is seen,
    # so one of the two is fixed with a warning and the other carries the combination
    unseen = [n for n in ("increase_j[1]", "increase_j[2]") if res.estimate(n).fixed]
    assert len(unseen) == 1 and any(w.startswith(unseen[0] + ":") for w in res.warnings)
    t_small = _loop_peaks_c(truth, data)[-1]
    assert loop_increase(res.wire, t_small)[0] == pytest.approx(
        loop_increase(truth, t_small)[0], abs=0.005
    )
    # no loop peaks outside the polynomial range below Af: eq. 6-14's q is not seen
    assert res.estimate("q_c").fixed and not res.estimate("q_c").determined
    fit_d = replay(res.wire, data).disp_mm + res.runs[0].offset_mm
    assert rmse(fit_d, data.disp_mm) < 2.0 * data.sigma_disp_mm
    assert_chapter_figure(
        triangle_loops(data.t_s, data.duty_pwm, data.disp_mm),
        triangle_loops(data.t_s, data.duty_pwm, fit_d),
        n_loops=3,
        small_peaks=1,
    )


@pytest.mark.slow
def test_ch6_recipe_fit_identifies_the_minor_loops(ch6_profile_run, tmp_path):
    """configs/profile_ch6.yaml itself (six triangles, 3910 s, pulse off): the chapter's figure,
    every polynomial-range relation determined, and a profile it was not fitted on."""
    from smarig.fit.synth import synth_run, triangles_duration_s, triangles_duty
    from smarig.plant import rig_preset

    truth = preset("ch6")
    data = load_run(ch6_profile_run)
    res = fit([data], ch6_base(), n_starts=1)
    assert_recovered(res, truth, ["h0_w_m2k", "as_c", "af_c", "ms_c", "mf_c", "stroke_m"])
    names = ["ms_s_c", "ms_f_c", "increase_j[1]", "increase_j[2]", "increase_j[3]"]
    assert_recovered(res, truth, names)
    assert res.estimate("q_c").fixed and any(w.startswith("q_c:") for w in res.warnings)
    fit_d = replay(res.wire, data).disp_mm + res.runs[0].offset_mm
    assert rmse(fit_d, data.disp_mm) < 2.0 * data.sigma_disp_mm
    assert_chapter_figure(
        triangle_loops(data.t_s, data.duty_pwm, data.disp_mm),
        triangle_loops(data.t_s, data.duty_pwm, fit_d),
        n_loops=len(CH6_PEAKS),
        small_peaks=2,
    )
    # a profile it was not fitted on: five faster triangles, pulse off
    peaks, slope = (2.2, 1.9, 1.7, 1.6, 1.5), 0.03
    other = load_run(
        synth_run(
            tmp_path / "other",
            truth,
            rig_preset("ch6"),
            triangles_duty(peaks, slope),
            triangles_duration_s(peaks, slope) + 5,
            seed=9,
            pulse_us=0.0,
            preset_name="ch6",
        )
    )
    assert rmse(replay(res.wire, other).disp_mm, other.disp_mm) < 0.03
