"""Multi-starts through smarig.parallel give the serial fit, value for value (slow: three
starts serially, then in a pool; about a minute each on the shared machine), and so do the
replays on threads the fit uses for its own stages when it has a pool (fast)."""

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


@pytest.fixture(scope="module")
def staged_case(binary_run, tmp_path_factory):
    """The binary run and minor loops (triangles to 3, 4, 5 V): more than their first cycles,
    so the fit runs its first-cycle stage (and stage 1b) before the multi-start."""
    from smarig.fit.synth import synth_run, triangles_duration_s, triangles_duty
    from smarig.plant import rig_preset

    peaks = [3.0, 4.0, 5.0]
    loops = synth_run(tmp_path_factory.mktemp("loops") / "run", sma1_truth(), rig_preset("sma1"),
                      triangles_duty(peaks, 0.5, rest_s=30.0),
                      triangles_duration_s(peaks, 0.5, rest_s=30.0), seed=2, preset_name="sma1",
                      mode="profile")
    off = sma1_base()
    base = replace(sma1_truth(), **{n: getattr(off, n) for n in NAMES})
    return [load_run(binary_run(5.0)), load_run(loops)], base


def test_replays_on_threads_give_the_same_residuals_and_jacobian(staged_case):
    from smarig.fit.core import FitProblem, Threads

    runs, base = staged_case
    names = [*NAMES, "q_c"]
    one = FitProblem(base, names, runs)
    x = one.x0() + 0.01
    with Threads(2) as th:
        two = FitProblem(base, names, runs, threads=th)
        assert two.threads is not None
        f2, j2 = two.residuals(x).copy(), two.jacobian(x).copy()
    f1, j1 = one.residuals(x), one.jacobian(x)
    assert np.array_equal(f1, f2) and np.array_equal(j1, j2)
    assert one.nfev == two.nfev == 1 + len(names)
    assert not np.array_equal(f1, FitProblem(base, names, runs).residuals(one.x0()))


@pytest.mark.parametrize(
    "where", [{"jobs": 2}, pytest.param({"dask": "local"}, marks=pytest.mark.slow)]
)
def test_a_staged_fit_on_a_pool_gives_the_serial_result(staged_case, where):
    """The first-cycle stage and stage 1b run here on two threads (the backend's two
    workers), the starts in the backend: the serial fit, value for value."""
    runs, base = staged_case
    serial = fit(runs, base, [*NAMES, "q_c"], n_starts=3, workers=1)
    with open_backend(**where) as be:
        par = fit(runs, base, [*NAMES, "q_c"], n_starts=3, backend=be)
    _same(serial, par)
