"""Multi-starts through smarig.parallel give the serial fit, value for value (slow: three
starts serially, then in a pool; about a minute each on the shared machine)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from fitcases import sma1_base, sma1_truth

from smarig.fit import fit, load_run
from smarig.parallel import open_backend

NAMES = ["h0_w_m2k", "as_c", "af_c", "stroke_m", "r_m_ohm"]


@pytest.fixture(scope="module")
def case(binary_run):
    data = load_run(binary_run(5.0))
    off = sma1_base()
    base = replace(sma1_truth(), **{n: getattr(off, n) for n in NAMES})
    return [data], base


def _same(a, b):
    assert a.wire == b.wire
    assert a.cost == b.cost and a.reduced_chi2 == b.reduced_chi2
    assert a.start_costs == b.start_costs and len(a.start_costs) == 3
    assert a.nfev == b.nfev
    assert a.warnings == b.warnings
    for ea, eb in zip(a.estimates, b.estimates, strict=True):
        assert ea.name == eb.name and ea.value == eb.value
        assert ea.sigma == eb.sigma or (np.isnan(ea.sigma) and np.isnan(eb.sigma))


@pytest.mark.slow
@pytest.mark.parametrize("where", [{"jobs": 2}, {"dask": "local"}])
def test_parallel_starts_give_the_serial_result(case, where):
    runs, base = case
    serial = fit(runs, base, NAMES, n_starts=3, workers=1)
    with open_backend(**where) as be:
        assert be.workers == 2
        par = fit(runs, base, NAMES, n_starts=3, backend=be)
    _same(serial, par)
