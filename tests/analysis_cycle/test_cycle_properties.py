"""cycle_figures over random synthetic cycles (hypothesis): the rules hold for any shape."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarig.analysis import cycle_figures

DT = 0.05


@settings(max_examples=60, deadline=None)
@given(
    t_ab=st.floats(0.5, 4.0),
    t_bc=st.floats(1.0, 6.0),
    hold=st.floats(2.0, 25.0),
    fall=st.floats(5.0, 40.0),
    top=st.floats(0.2, 1.5),
    dip=st.floats(-0.1, 0.0),
    offset=st.floats(-0.03, 0.03),
    base=st.floats(-0.5, 0.5),
    sigma=st.sampled_from([0.0, 0.001, 0.003]),
    seed=st.integers(0, 1000),
)
def test_random_piecewise_cycles(t_ab, t_bc, hold, fall, top, dip, offset, base, sigma, seed):
    on = 5.0
    b = on + t_ab
    off = b + t_bc
    d0 = off + hold
    f = d0 + fall
    end = f + 20.0
    t = np.arange(0.0, end, DT)
    y = np.interp(t, [0, on, b, off, d0, f, end], [0, 0, dip, top, top, offset, offset])
    y = y + base + np.random.default_rng(seed).normal(0.0, sigma, len(t))
    fig = cycle_figures(t, y, on, off)
    delta = max(0.03 * top, 4 * sigma / np.sqrt(5))
    rise = (top - dip) / t_bc
    drop = (top - offset) / fall
    slack = 3 * DT + 3 * sigma / min(rise, drop)
    assert fig.max_disp_mm == pytest.approx(top, abs=0.01 + 3 * sigma)
    assert fig.b_s == pytest.approx(b + delta / rise, abs=slack + 2 * DT)
    assert fig.ms_s == pytest.approx(d0 + 0.1 * top / drop, abs=slack + 0.02 * top / drop)
    assert fig.mf_s == pytest.approx(f - delta / drop, abs=slack + 0.02 / drop)
    assert fig.offset_mm == pytest.approx(offset, abs=0.003 + sigma)
    assert fig.T_ab_s + fig.T_bc_s == pytest.approx(off - on)
    assert fig.cycle_s == pytest.approx((off - on) + (fig.mf_s - off))
    assert on <= fig.b_s < off < fig.ms_s < fig.mf_s
