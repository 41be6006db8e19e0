"""cycle_figures on the simulated, noisy 20 Hz ADC trace against the model's ground truth.

Tolerances (documented in docs/simulator.md):

- against the same criteria applied to the noise-free, unquantised displacement:
  b and d within 0.15 s (3 samples), f within 1.5 s (the tail approach is slow,
  so a few microns of noise move the crossing by a second), maximum within 0.01 mm;
- against the phase events of the model: b lies between the time xi first
  exceeds 0.001 and the time it reaches 0.15 (the stroke must be visible above
  the dip); d lies after xi starts to fall and before it is down to 0.8 (the
  90 % displacement rule falls a little below 90 % austenite because the
  wire's thermal contraction keeps adding stroke while it cools); at f, xi is below 0.1 and it reaches
  0.02 within 5 s of f.
"""

from __future__ import annotations

import numpy as np
import pytest

from smarig.analysis import cycle_figures
from smarig.plant.calibration import run_binary


@pytest.fixture(scope="module", params=[("sma1", 5.0), ("sma2", 3.0), ("sma1", 8.0)])
def run(request):
    wire, heat = request.param
    return run_binary(wire, heat, seed=11)


def test_noisy_trace_agrees_with_noise_free_criteria(run):
    tr, f = run.trace, run.figures
    clean = cycle_figures(tr.t_s, tr.true_disp_mm, f.heat_on_s, f.heat_off_s)
    assert f.b_s == pytest.approx(clean.b_s, abs=0.15)
    assert f.ms_s == pytest.approx(clean.ms_s, abs=0.15)
    assert f.mf_s == pytest.approx(clean.mf_s, abs=1.5)
    assert f.max_disp_mm == pytest.approx(clean.max_disp_mm, abs=0.01)


def test_points_bracket_the_phase_events(run):
    tr, f, k = run.trace, run.figures, run.index
    t, xi = tr.t_s, tr.xi[:, k]
    t_start = t[np.argmax(xi > 0.001)]
    t_visible = t[np.argmax(xi >= 0.15)]
    assert t_start <= f.b_s <= t_visible
    after = t >= f.release_s
    top = xi[after].max()
    i_fall = np.nonzero(after & (xi < top - 1e-6))[0][0]
    i_80 = np.nonzero(after & (xi < 0.8))[0][0]
    assert t[i_fall] <= f.ms_s <= t[i_80]
    assert np.interp(f.mf_s, t, xi) < 0.1
    t_done = t[np.nonzero((t > f.ms_s) & (xi < 0.02))[0][0]]
    assert abs(t_done - f.mf_s) <= 5.0
