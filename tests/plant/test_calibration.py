"""The presets against the thesis's chapter 3 and 4 tables (docs/simulator.md).

Every simulated figure comes from the noisy 20 Hz ADC trace of a settled two-wire
rig with the measurement pulse, analysed by smarig.analysis.cycle (not from the
model's state); resistances from the tap counts by eq. 3-1.
"""

from __future__ import annotations

import numpy as np
import pytest

from smarig.plant.calibration import (
    THESIS_CORNERS,
    THESIS_CYCLE,
    THESIS_LATENCY_SMA1,
    corner_resistances,
    run_binary,
)


@pytest.fixture(scope="module")
def latency_runs():
    return {h: run_binary("sma1", h, seed=1) for h in sorted(THESIS_LATENCY_SMA1)}


@pytest.fixture(scope="module", params=["sma1", "sma2"])
def cycle_run(request):
    wire = request.param
    return wire, run_binary(wire, THESIS_CYCLE[wire]["heat_s"], seed=2)


def test_latency_table_sma1(latency_runs):
    for heat, (t_cd, d_max) in THESIS_LATENCY_SMA1.items():
        f = latency_runs[heat].figures
        assert f.T_cd_s == pytest.approx(t_cd, rel=0.25), f"{heat} s pulse"
        assert f.max_disp_mm == pytest.approx(d_max, abs=0.05), f"{heat} s pulse"
    t_cd = [latency_runs[h].figures.T_cd_s for h in sorted(latency_runs)]
    assert np.all(np.diff(t_cd) > 0), "latency must rise with heating time"


def test_cycle_breakdown_rows(cycle_run):
    wire, run = cycle_run
    row, f = THESIS_CYCLE[wire], run.figures
    for key in ("T_ab_s", "T_bc_s", "T_cd_s", "T_df_s"):
        assert getattr(f, key) == pytest.approx(row[key], rel=0.25), key
    assert f.cycle_s == pytest.approx(row["cycle_s"], rel=0.10)
    assert f.max_disp_mm == pytest.approx(row["max_disp_mm"], abs=0.05)
    assert abs(f.offset_mm) < 0.05  # "a few hundredths of a mm off zero" at most


def test_corner_resistances_and_loop_shape(cycle_run):
    wire, run = cycle_run
    r = corner_resistances(run)
    target = THESIS_CORNERS[wire]
    for key in ("R_mf", "R_as", "R_af", "R_ms"):
        assert r[key] == pytest.approx(target[key], abs=0.005), key
    # heating: rise then fall; cooling: fall then rise back
    assert r["R_as"] > r["R_mf"]
    assert r["R_af"] < r["R_as"]
    assert r["R_ms"] < r["R_af"]
    assert r["R_mf"] > r["R_ms"]
    # measured range of the thesis's wires, leads included
    assert 1.35 <= min(r.values()) and max(r.values()) <= 1.6


def test_pre_stroke_dip(cycle_run):
    wire, run = cycle_run
    t, d, f = run.trace.t_s, run.trace.disp_mm, run.figures
    dip = d[(t >= f.heat_on_s) & (t <= f.b_s + 0.5)].min() - np.median(d[t < f.heat_on_s])
    assert dip == pytest.approx(THESIS_CORNERS[wire]["min_mm"], abs=0.03)


def test_reading_during_cooling_slows_it():
    # "cooling measurably slows when resistance is read during cooling"
    with_pulse = run_binary("sma1", 5.0, seed=3).figures
    without = run_binary("sma1", 5.0, seed=3, pulse_s=0.0).figures
    assert with_pulse.T_cd_s > without.T_cd_s
    assert with_pulse.T_df_s > without.T_df_s + 1.0
