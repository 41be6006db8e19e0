"""cycle_figures on synthetic traces whose boundaries are known exactly."""

from __future__ import annotations

import numpy as np
import pytest

from smarig.analysis import CycleFigures, cycle_figures
from smarig.errors import AnalysisError

DT = 0.05


def piecewise(t: np.ndarray, knots: list[tuple[float, float]]) -> np.ndarray:
    ts, ys = zip(*knots, strict=True)
    return np.interp(t, ts, ys)


def synthetic(
    heat_on=5.0,
    b=6.8,
    c=10.0,
    d=23.0,
    f=59.0,
    dip=-0.08,
    top=0.84,
    offset=0.03,
    end=90.0,
    base=0.2,
):
    """Baseline, a linear dip to its bottom at b, a linear rise to top at c, flat until d,
    linear fall to the offset at f, flat tail."""
    t = np.arange(0.0, end + DT / 2, DT)
    y = piecewise(
        t,
        [(0.0, 0.0), (heat_on, 0.0), (b, dip), (c, top), (d, top), (f, offset), (end, offset)],
    )
    return t, y + base


RISE = (0.84 + 0.08) / (10.0 - 6.8)  # mm/s, synthetic() default stroke
FALL = (0.84 - 0.03) / (59.0 - 23.0)


def test_exact_boundaries_within_one_sample():
    heat_on, heat_off = 5.0, 10.0
    t, y = synthetic(heat_on=heat_on, b=6.8, c=heat_off, d=23.0, f=59.0)
    frac = 0.002
    fig = cycle_figures(t, y, heat_on, heat_off, smooth_samples=1, meet_fraction=frac)
    assert isinstance(fig, CycleFigures)
    delta = frac * 0.84  # the rule: "within delta of the line"
    # d is the first fall below 90 % of the maximum: on the ramp from 0.84 at 23 s to 0.03 at 59 s
    d_expected = 23.0 + (0.84 - 0.9 * 0.84) / FALL
    assert fig.max_disp_mm == pytest.approx(0.84, abs=1e-9)
    assert fig.b_s == pytest.approx(6.8 + delta / RISE, abs=DT)
    assert fig.ms_s == pytest.approx(d_expected, abs=DT)
    assert fig.mf_s == pytest.approx(59.0 - delta / FALL, abs=DT)
    assert fig.offset_mm == pytest.approx(0.03, abs=1e-9)
    assert fig.T_ab_s == pytest.approx(1.8 + delta / RISE, abs=DT)
    assert fig.T_ab_s + fig.T_bc_s == pytest.approx(heat_off - heat_on, abs=1e-12)
    assert fig.T_cd_s == pytest.approx(d_expected - heat_off, abs=DT)
    assert fig.T_df_s == pytest.approx(59.0 - delta / FALL - d_expected, abs=2 * DT)
    assert fig.cycle_s == pytest.approx(
        (heat_off - heat_on) + (59.0 - delta / FALL - heat_off), abs=DT
    )


def test_default_smoothing_locates_kinks_within_two_samples():
    # The 5-sample centred average rounds a kink over +-2 samples.
    t, y = synthetic(b=7.0, c=10.0, d=25.0, f=60.0)
    fig = cycle_figures(t, y, 5.0, 10.0, meet_fraction=0.0005)
    assert fig.b_s == pytest.approx(7.0, abs=2 * DT)
    assert fig.mf_s == pytest.approx(60.0, abs=2 * DT)


def test_noise_does_not_move_points_much():
    rng = np.random.default_rng(7)
    t, y = synthetic(b=6.8, c=10.0, d=23.0, f=59.0)
    noisy = y + rng.normal(0.0, 0.003, len(t))
    clean = cycle_figures(t, y, 5.0, 10.0)
    fig = cycle_figures(t, noisy, 5.0, 10.0)
    # 0.3 s: the 90 % level moves with the noisy maximum on a 0.02 mm/s ramp
    assert fig.b_s == pytest.approx(clean.b_s, abs=0.15)
    assert fig.ms_s == pytest.approx(clean.ms_s, abs=0.3)
    assert fig.mf_s == pytest.approx(clean.mf_s, abs=0.5)
    assert fig.max_disp_mm == pytest.approx(0.84, abs=0.01)


def test_dip_is_not_taken_as_stroke_start():
    # A deep, long dip: b is where the rise begins, not where the dip begins.
    t, y = synthetic(heat_on=5.0, b=8.0, dip=-0.15, c=11.0, d=25.0, f=60.0)
    fig = cycle_figures(t, y, 5.0, 11.0, smooth_samples=1, meet_fraction=0.0005)
    assert fig.b_s == pytest.approx(8.0, abs=DT)


def test_release_later_than_heat_off_and_end_s():
    # PRFC-like: heating off at 10 s, held until 20 s, extension from 20 s.
    t, y = synthetic(c=10.0, d=20.0, f=45.0, end=120.0)
    y[t > 80.0] += 0.5  # a next cycle after end_s must be ignored
    fig = cycle_figures(t, y, 5.0, 10.0, release_s=20.0, end_s=79.0)
    assert fig.release_s == 20.0
    assert fig.T_cd_s == pytest.approx((0.84 * 0.1) / 0.81 * 25.0, abs=0.1)
    assert fig.cycle_s == pytest.approx(5.0 + (fig.mf_s - 20.0), abs=1e-12)


def test_max_after_heat_off_creep():
    # Displacement keeps creeping up after heating off (thermal contraction): the 90 %
    # rule is applied after the maximum.
    t = np.arange(0.0, 100.0, DT)
    y = piecewise(
        t, [(0, 0), (5, 0), (7, 0), (10, 0.81), (20, 0.9), (35, 0.9), (70, 0.0), (100, 0.0)]
    )
    fig = cycle_figures(t, y, 5.0, 10.0, smooth_samples=1)
    assert fig.max_disp_mm == pytest.approx(0.9, abs=1e-9)
    assert fig.ms_s == pytest.approx(35.0 + 0.09 / 0.9 * 35.0, abs=DT)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(top=0.005, dip=0.0, offset=0.0), "no stroke"),
        (dict(end=25.0, f=59.0), "never fell below 90"),
        (dict(end=62.0, f=59.5), "tail is flat"),
    ],
)
def test_errors_name_the_reason(kwargs, message):
    t, y = synthetic(**kwargs)
    with pytest.raises(AnalysisError, match=message):
        cycle_figures(t, y, 5.0, 10.0)


def test_still_falling_tail_is_rejected():
    t = np.arange(0.0, 80.0, DT)
    y = piecewise(t, [(0, 0), (5, 0), (7, 0), (10, 0.8), (20, 0.8), (80, 0.05)])
    with pytest.raises(AnalysisError, match="tail is flat"):
        cycle_figures(t, y, 5.0, 10.0)


def test_bad_inputs():
    t, y = synthetic()
    with pytest.raises(AnalysisError, match="equal length"):
        cycle_figures(t, y[:-1], 5.0, 10.0)
    with pytest.raises(AnalysisError, match="heat_on < heat_off"):
        cycle_figures(t, y, 10.0, 5.0)
    with pytest.raises(AnalysisError, match="strictly increasing"):
        cycle_figures(t[::-1], y, 5.0, 10.0)
