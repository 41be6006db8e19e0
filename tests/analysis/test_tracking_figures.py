"""Tracking figures of a closed-loop trace with a known response."""

from __future__ import annotations

import numpy as np
import pytest

from smarig.analysis.tracking import final_fall_index, tracking_figures
from smarig.errors import AnalysisError

DT = 0.05
ZETA, WN = 0.5, 2.0  # damping, natural frequency (rad/s)
UP, DOWN, COOL_START, COOL_END = 10.0, 60.0, 62.0, 63.5


def response(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reference step 0 -> 1 mm at UP, back to 0 at DOWN; second-order response; steep fall to a tail."""
    ref = np.where((t >= UP) & (t < DOWN), 1.0, 0.0)
    s = np.clip(t - UP, 0.0, None)
    wd = WN * np.sqrt(1 - ZETA**2)
    phi = np.arccos(ZETA)
    y = 1 - np.exp(-ZETA * WN * s) / np.sqrt(1 - ZETA**2) * np.sin(wd * s + phi)
    y = np.where(t < UP, 0.0, y)
    fall = np.interp(t, [COOL_START, COOL_END], [1.0, 0.01])
    y = np.where(t >= COOL_START, fall * y[np.searchsorted(t, COOL_START)], y)
    return y, ref


@pytest.fixture(scope="module")
def fig():
    t = np.round(np.arange(0.0, 90.0 + DT / 2, DT), 6)
    y, ref = response(t)
    return t, y, ref, tracking_figures(t, y, ref)


def test_window(fig):
    t, y, ref, f = fig
    assert f.ref_start_s == pytest.approx(UP, abs=DT)
    assert f.ref_fall_s == pytest.approx(DOWN - DT, abs=DT)


def test_overshoot_and_errors(fig):
    t, y, ref, f = fig
    expected = np.exp(-np.pi * ZETA / np.sqrt(1 - ZETA**2))  # 16.3 % of the 1 mm step
    assert f.overshoot_mm == pytest.approx(expected, abs=2e-3)
    w = (t >= UP) & (t < DOWN)
    assert f.rmse_mm == pytest.approx(np.sqrt(np.mean((y[w] - ref[w]) ** 2)), rel=0.02)
    assert f.max_err_mm == pytest.approx(1.0, abs=1e-9)  # the step itself
    # 2 % settling of a second-order system: last exit from the band, measured on the trace
    out = np.nonzero(w & (np.abs(y - 1.0) > 0.02))[0]
    assert f.settling_s == pytest.approx(t[out[-1]] - UP, abs=2 * DT)


def test_cooling_done(fig):
    assert fig[3].cooling_done_s == pytest.approx(COOL_END - DOWN, abs=DT)


def test_ramp_down_fall_starts_at_its_top():
    ref = np.concatenate(
        [np.zeros(10), np.linspace(0, 1, 20), np.ones(30), np.linspace(1, 0, 15), np.zeros(5)]
    )
    assert final_fall_index(ref) == 60  # the ramp down starts from sample 60 (value 1.0)
    assert final_fall_index(np.ones(10)) is None


def test_no_reference_refused():
    t = np.arange(0, 10, DT)
    with pytest.raises(AnalysisError, match="reference"):
        tracking_figures(t, np.zeros_like(t), np.full_like(t, np.nan))


def test_trace_that_never_reaches_the_reference_has_no_settling_time():
    """A loop that stalls at 30 % of its step (python-control's step_info cannot
    place its rise band): the figures are still reported, settling time None."""
    t = np.round(np.arange(0.0, 90.0 + DT / 2, DT), 6)
    ref = np.where((t >= UP) & (t < DOWN), 1.0, 0.0)
    y = np.where(t >= UP, 0.3 * (1 - np.exp(-(t - UP))), 0.0)
    y = np.where(t >= COOL_START, np.interp(t, [COOL_START, COOL_END], [0.3, 0.003]), y)
    f = tracking_figures(t, y, ref)
    assert f.settling_s is None
    assert f.max_err_mm == pytest.approx(1.0, abs=0.01)
    assert f.overshoot_mm == pytest.approx(0.0, abs=1e-9)
