"""``smarig fit`` on the node wire (docs/fitting.md, "Node wires").

The truth is the shipped ``sma1_nodes``; the fit starts from a base that is off in
convection, the transformation temperatures, the stroke, the spread along the wire and
the ends' heat capacity, fits two binary runs (5 s and 3 s heating) and predicts two it
was not fitted on (4 s and 7 s). The floors are the fit's (held-out displacement RMSE
under 0.03 mm, T_cd within 15 %); the tolerances below are tighter, near what the true
wire itself gives on the same noisy runs, so a fit that only scrapes the floor fails.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from smarig.analysis.cycle import cycle_figures
from smarig.fit import fit, load_run, replay
from smarig.fit.synth import binary_duty, synth_run
from smarig.plant import preset, rig_preset


@pytest.fixture(scope="module")
def node_runs(tmp_path_factory):
    truth = preset("sma1_nodes")
    runs = {}
    for heat_s, seed in ((5.0, 1), (3.0, 2), (4.0, 11), (7.0, 12)):
        out = tmp_path_factory.mktemp(f"nodes_{heat_s:g}s")
        path = synth_run(out / "run", truth, rig_preset("sma1"), binary_duty(5.0, heat_s), 150.0,
                         seed=seed, preset_name="sma1_nodes", mode="binary")
        runs[heat_s] = load_run(path)
    return truth, runs


def _off(truth):
    return replace(truth, h0_w_m2k=truth.h0_w_m2k * 1.15, as_c=truth.as_c + 2.0,
                   af_c=truth.af_c - 3.0, ms_c=truth.ms_c + 2.0, e_c=truth.e_c + 2.0,
                   mf_c=truth.mf_c - 2.0, stroke_m=truth.stroke_m * 0.95,
                   end_heat_capacity_j_k=truth.end_heat_capacity_j_k * 2.0, ttr_spread_k=3.0)


def _rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def test_default_fit_of_node_runs_recovers_the_wire_and_predicts_held_out_runs(node_runs):
    truth, runs = node_runs
    res = fit([runs[5.0], runs[3.0]], _off(truth), n_starts=2)
    spread = res.estimate("ttr_spread_k")
    assert spread.determined and spread.value == pytest.approx(truth.ttr_spread_k, abs=0.4)
    for name, tol in (("as_c", 0.5), ("af_c", 0.5), ("ms_c", 0.5), ("mf_c", 1.0)):
        assert res.estimate(name).value == pytest.approx(getattr(truth, name), abs=tol), name
    assert res.estimate("stroke_m").value == pytest.approx(truth.stroke_m, rel=0.005)
    assert res.estimate("h0_w_m2k").value == pytest.approx(truth.h0_w_m2k, rel=0.05)
    for heat_s in (4.0, 7.0):
        run = runs[heat_s]
        pred = replay(res.wire, run).disp_mm
        own = replay(truth, run).disp_mm
        # the floor is 0.03 mm; the true wire gives about 3-4 um on these runs
        assert _rmse(pred, run.disp_mm) < 1.5 * _rmse(own, run.disp_mm)
        meas = cycle_figures(run.t_s, run.disp_mm, 5.0, 5.0 + heat_s)
        got = cycle_figures(run.t_s, pred, 5.0, 5.0 + heat_s)
        assert got.T_cd_s == pytest.approx(meas.T_cd_s, rel=0.03)  # floor 15 %


def test_the_ends_heat_capacity_is_reported_as_unseen_by_binary_runs(node_runs):
    """Freed by name, the ends' heat capacity is not determined by two binary runs: the fit
    says so and keeps the base's value instead of reporting a number it cannot see."""
    truth, runs = node_runs
    base = _off(truth)
    res = fit([runs[5.0], runs[3.0]], base, ["h0_w_m2k", "as_c", "af_c", "stroke_m",
                                             "end_heat_capacity_j_k"], n_starts=1)
    est = res.estimate("end_heat_capacity_j_k")
    assert not est.determined
    assert res.wire.end_heat_capacity_j_k == base.end_heat_capacity_j_k
    assert any("end_heat_capacity_j_k" in w for w in res.warnings)
