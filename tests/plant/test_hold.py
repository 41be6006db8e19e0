"""The held-displacement figure of the calibration (`hold_max_mm`) and lower-bound rows."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from smarig.errors import PlantError
from smarig.plant import fastsim
from smarig.plant.calibrate import (
    Figure,
    hold_curve_mm,
    hold_max_mm,
    load_figures,
    markdown_table,
    residuals,
)
from smarig.plant.params import RIG_PRESETS, preset

RIG = RIG_PRESETS["sma1"]


def test_the_held_displacement_is_what_the_two_wire_rig_holds_at_that_duty():
    # the copies-in-one-kernel-call shortcut against the rig itself: SMA1 heated at a
    # constant duty for 90 s while SMA2 idles, both pulsed, through fastsim.run
    a, b = preset("sma1_nodes"), preset("sma2_nodes")
    duties = (0.2, 0.3)
    curve, _ = hold_curve_mm(a, RIG, b, duties)
    for d, held in zip(duties, curve, strict=True):
        n = int(round(90.0 / 0.05)) + 1
        u = np.zeros((n, 2))
        u[:, 0] = d
        r = fastsim.run([a, b], RIG, u)
        # the shortcut keeps the idle wire at its settled state; on the rig it still drifts
        # by a few nanometres over the 90 s (the fit's scale for this row is 20 um)
        assert held == pytest.approx(r.disp_mm[-1] - r.disp_mm[0], abs=1e-4)


def test_a_thermally_longer_austenite_holds_less():
    # the hold is below the stroke by the hot austenite's expansion: L alpha_A (T - T_amb)
    # is 0.14 m x 10e-6 /K x ~70 K = 0.1 mm between alpha_A 5e-6 and 15e-6 /K
    a, b = preset("sma1_nodes"), preset("sma2_nodes")
    lo = hold_max_mm(replace(a, alpha_a_per_k=5e-6), RIG, b)
    hi = hold_max_mm(replace(a, alpha_a_per_k=15e-6), RIG, b)
    assert 0.06 < lo - hi < 0.2


def test_the_hold_uses_only_duties_that_keep_the_wire_below_the_cap():
    a, b = preset("sma2_nodes"), preset("sma1_nodes")
    curve, temp = hold_curve_mm(a, RIG, b)
    assert np.all(np.diff(temp) > 0)  # more duty, a hotter wire
    for cap in (90.0, 110.0, 130.0):
        best = hold_max_mm(a, RIG, b, max_temp_c=cap)
        below = curve[temp <= cap]
        # at least the best duty under the cap; at most the best duty of the next one
        # (the cap's duty is interpolated, an interior best refined by a parabola)
        nxt = curve[: len(below) + 1]
        assert below.max() - 1e-12 <= best <= nxt.max() + 0.01, (cap, best)
    assert hold_max_mm(a, RIG, b, max_temp_c=20.0) != hold_max_mm(a, RIG, b, max_temp_c=20.0)


def _fig(value: float, bound: str) -> Figure:
    return Figure("x", "s", "sma1", 0.0, 5.0, "hold_max_mm", value, 0.02, "0.02", "calibration",
                  0.0, bound)


def test_a_lower_bound_row_counts_only_below_its_value():
    f = _fig(0.64, "min")
    assert residuals({"x": 0.70}, [f])[0] == 0.0
    assert residuals({"x": 0.62}, [f])[0] == pytest.approx(-1.0)
    assert residuals({"x": 0.70}, [_fig(0.64, "")])[0] == pytest.approx(3.0)
    table = markdown_table([f], {"x": 0.63}, {})
    assert "at least 0.640" in table and "| NO |" in table
    assert "| yes |" in markdown_table([f], {"x": 0.65}, {})


def test_the_data_file_bounds_the_holds_and_rejects_an_unknown_bound(tmp_path):
    figs, _ = load_figures()
    holds = {f.id: f for f in figs if f.quantity == "hold_max_mm"}
    assert {f.bound for f in holds.values()} == {"min"}
    assert {f.wire for f in holds.values()} == {"sma1", "sma2"}
    bad = tmp_path / "f.yaml"
    bad.write_text(
        "figures:\n  - {id: a, source: s, wire: sma1, quantity: hold_max_mm, value: 1,"
        " tol: 0.1, bound: max, use: check}\n"
    )
    with pytest.raises(PlantError, match="bound: expected min"):
        load_figures(bad)
