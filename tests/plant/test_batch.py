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
