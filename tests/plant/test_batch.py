"""The vectorised batch form agrees with the single-rig kernel."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarig.errors import PlantError
from smarig.plant import PRESETS, RIG_PRESETS, Rig, preset
from smarig.plant.batch import BatchWires
from smarig.plant.rig import WireSim


def test_matches_wiresim_on_random_duties():
    rng = np.random.default_rng(0)
    wires = [preset("sma1"), preset("sma2"), preset("ch6"), preset("sma1", ambient_c=30.0)]
    params = RIG_PRESETS["sma1"]
    batch = BatchWires(wires, params)
    sims = [WireSim(w, params) for w in wires]
    worst_t = worst_x = 0.0
    for k in range(4000):
        d = (
            rng.uniform(0, 1, len(wires))
            if (k // 150) % 2 == 0
            else rng.uniform(0, 0.2, len(wires))
        )
        batch.step(0.05, d)
        for s, dd in zip(sims, d, strict=True):
            s.advance(0.05, float(dd))
        worst_t = max(worst_t, np.abs(np.array([s.t_c for s in sims]) - batch.temperature_c).max())
        worst_x = max(worst_x, np.abs(np.array([s.xi for s in sims]) - batch.xi).max())
    assert worst_t < 1e-9 and worst_x < 1e-9
    assert np.allclose([s.r_ohm for s in sims], batch.r_ohm, atol=1e-12)


def _run_both(wires, schedule):
    """Step a batch and one WireSim per wire through ``schedule`` [(dt, duties)].

    Returns the worst |dT| and |dxi| over the run and the batch's xi after every step.
    """
    params = RIG_PRESETS["sma1"]
    batch = BatchWires(wires, params)
    sims = [WireSim(w, params) for w in wires]
    worst_t = worst_x = 0.0
    trace = []
    for dt, d in schedule:
        batch.step(dt, d)
        trace.append(batch.xi)
        for s, dd in zip(sims, d, strict=True):
            s.advance(dt, float(dd))
        worst_t = max(worst_t, np.abs(np.array([s.t_c for s in sims]) - batch.temperature_c).max())
        worst_x = max(worst_x, np.abs(np.array([s.xi for s in sims]) - batch.xi).max())
    return worst_t, worst_x, np.array(trace)


def test_matches_wiresim_with_pulse_split_steps_and_long_steps():
    # The 1.1 ms measurement pulse then 48.9 ms at the duty (the split that
    # starts a branch inside a step, so most transforming wires are refined),
    # and steps longer than max_substep_s (several internal substeps).
    rng = np.random.default_rng(3)
    wires = [preset("sma1"), preset("sma2"), preset("ch6"), preset("sma1", ambient_c=40.0)] * 3
    n = len(wires)
    schedule = []
    for k in range(1400):
        d = rng.uniform(0, 1, n) if (k // 100) % 2 == 0 else rng.uniform(0, 0.02, n)
        if k % 5 == 4:
            schedule.append((0.17, d))
        else:
            schedule += [(0.0011, np.ones(n)), (0.0489, d)]
    worst_t, worst_x, xi = _run_both(wires, schedule)
    assert worst_t < 1e-9 and worst_x < 1e-9
    assert xi.max() == 1.0
    assert np.all(((xi > 0.05) & (xi < 0.95)).sum(axis=0) > 50)  # every wire on its branches


def test_matches_wiresim_when_no_wire_or_every_wire_transforms():
    # All wires cold and off (every branch flat: no wire is solved), then all
    # at full power from the same state (every wire starts its branch in the
    # same step), then all cooling through their loops together.
    wires = [preset("sma1")] * 6 + [preset("ch6")] * 6
    n = len(wires)
    schedule = [(0.05, np.zeros(n))] * 50
    schedule += [(0.05, np.ones(n))] * 150 + [(0.05, np.zeros(n))] * 600
    worst_t, worst_x, xi = _run_both(wires, schedule)
    assert worst_t < 1e-9 and worst_x < 1e-9
    assert np.all(xi[:50] == 0.0) and np.all(xi[199] == 1.0) and np.all(xi[-1] < 0.5)


@pytest.mark.parametrize(("name", "on"), [("ch6", 40), ("sma1", 80)])
def test_minor_loops_with_reversals_mid_branch_match_wiresim(name, on):
    # Heating to a range of peaks inside the transformation (minor loops, with
    # their increase and maintaining stages on cooling), then reheating and
    # recooling from the middle of those branches.
    duty = np.linspace(0.6, 0.9, 4)
    schedule = [(0.05, duty)] * on
    for heat, cool in ((0, 60), (on // 2, 30), (on // 4, 40), (on // 8, 300)):
        schedule += [(0.05, duty)] * heat + [(0.05, duty * 0.05)] * cool
    worst_t, worst_x, xi = _run_both([preset(name)] * 4, schedule)
    assert worst_t < 1e-9 and worst_x < 1e-9
    peaks = xi[:on].max(axis=0)
    assert np.all(np.diff(peaks) > 0) and 0.05 < peaks[0] and peaks[-1] < 0.999  # partial loops


def test_state_arrays_read_before_a_step_keep_their_values():
    b = BatchWires.from_preset("sma1", 3)
    t0, xi0, r0 = b.temperature_c, b.xi, b.r_ohm
    copies = t0.copy(), xi0.copy(), r0.copy()
    for _ in range(400):
        b.step(0.05, np.ones(3))
    assert b.xi.min() > 0.5
    for before, copy in zip((t0, xi0, r0), copies, strict=True):
        np.testing.assert_array_equal(before, copy)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 1), st.integers(1, 100)), min_size=1, max_size=15))
def test_one_wire_rig_and_batch_agree_on_output(segs):
    rig = Rig.from_presets(["sma1"], noise=False)
    batch = BatchWires([preset("sma1")], RIG_PRESETS["sma1"])
    for d, n in segs:
        for _ in range(n):
            rig.step(0.05, [d])
            batch.step(0.05, np.array([d]))
    tr = rig.truth()
    assert batch.temperature_c[0] == pytest.approx(tr.temperature_c[0], abs=1e-9)
    assert batch.xi[0] == pytest.approx(tr.xi[0], abs=1e-9)
    assert batch.displacement_mm[0] == pytest.approx(tr.displacement_mm, abs=1e-9)
    assert batch.force_n[0] == pytest.approx(tr.force_n, abs=1e-9)


def test_from_preset_sweeps_a_parameter():
    amb = np.linspace(15.0, 35.0, 5)
    b = BatchWires.from_preset("sma1", 5, ambient_c=amb)
    np.testing.assert_allclose(b.temperature_c, amb)
    for _ in range(200):
        b.step(0.05, np.ones(5))
    assert np.all(np.diff(b.temperature_c) > 0)  # warmer air, hotter wire
    with pytest.raises(PlantError, match="shape"):
        BatchWires.from_preset("sma1", 5, ambient_c=[1.0, 2.0])
    with pytest.raises(PlantError, match="expected one of"):
        BatchWires.from_preset("nope", 2)
    with pytest.raises(PlantError, match="duties"):
        b.step(0.05, np.ones(4))
    assert PRESETS["sma1"].ambient_c == 24.0
