"""Grid and Monte Carlo expansion of smarig sweep (no runs)."""

from __future__ import annotations

import numpy as np
import pytest

from smarig.sweep import SweepError, build_spec, parse_values
from smarig.sweep.spec import classify, parse_dist

WIRES = ("sma1", "sma2")


def test_values_list_range_and_yaml_list():
    assert parse_values("4,5,6") == [4, 5, 6]
    assert parse_values("a, true ,2.5") == ["a", True, 2.5]
    assert parse_values("3:6") == [3, 4, 5, 6]  # stop included
    assert parse_values("18:30:6") == [18, 24, 30]
    assert parse_values("3:6:0.5") == [3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0]
    assert parse_values("0.1:0.3:0.1") == [0.1, 0.2, 0.3]  # no float drift drops the stop
    assert parse_values("[{sma1: 4, sma2: 2}, {sma1: 5, sma2: 3}]") == [
        {"sma1": 4, "sma2": 2}, {"sma1": 5, "sma2": 3}]


@pytest.mark.parametrize("bad", ["", "6:3", "1:2:0", "1:2:-1", "[]", "[1, 2"])
def test_bad_values_are_refused_with_the_flag(bad):
    with pytest.raises(SweepError, match="--grid"):
        parse_values(bad, "--grid x")


def test_distributions():
    d = parse_dist("normal(81, 1.5)")
    assert (d.kind, d.a, d.b) == ("normal", 81.0, 1.5)
    assert str(parse_dist("uniform(22,26)")) == "uniform(22,26)"
    for bad in ("normal(1)", "gauss(1,2)", "uniform(3,2)", "normal(1,-1)", "normal(a,1)"):
        with pytest.raises(SweepError, match="--vary"):
            parse_dist(bad)


def test_keys_are_port_wire_or_recipe():
    assert classify("ambient", WIRES).kind == "port"
    assert classify("substep_ms", WIRES).kind == "port"
    k = classify("sma1.af_c", WIRES)
    assert (k.kind, k.wire, k.field) == ("wire", "sma1", "af_c")
    assert classify("controller.heating.heat_s", WIRES).kind == "recipe"
    assert classify("sma3.af_c", WIRES).kind == "recipe"  # not a wire of this recipe
    with pytest.raises(SweepError, match="not a wire parameter"):
        classify("sma1.afc", WIRES)
    for reserved in ("wires", "realtime"):
        with pytest.raises(SweepError, match="set by the sweep"):
            classify(reserved, WIRES)


def test_grid_times_seeds_in_order_last_key_fastest():
    spec = build_spec(["controller.heating.heat_s=3:5", "ambient=18,30"], [], WIRES,
                      seeds="1:4")
    pts = list(spec.points())
    assert spec.n_points == len(pts) == 3 * 2 * 4
    assert pts[0] == {"controller.heating.heat_s": 3, "ambient": 18, "seed": 1}
    assert pts[1] == {"controller.heating.heat_s": 3, "ambient": 18, "seed": 2}
    assert pts[4] == {"controller.heating.heat_s": 3, "ambient": 30, "seed": 1}
    assert pts[-1] == {"controller.heating.heat_s": 5, "ambient": 30, "seed": 4}
    assert [k.name for k in spec.keys] == ["controller.heating.heat_s", "ambient", "seed"]


def test_monte_carlo_draws_are_seeded_and_follow_the_distribution():
    spec = build_spec(["ambient=20,28"], ["sma1.af_c=normal(81,1.5)", "sma2.af_c=uniform(79,83)"],
                      WIRES, samples=400, seeds="0,1")
    pts = list(spec.points())
    assert len(pts) == spec.n_points == 2 * 400 * 2
    again = list(build_spec(["ambient=20,28"], ["sma1.af_c=normal(81,1.5)",
                                                "sma2.af_c=uniform(79,83)"],
                            WIRES, samples=400, seeds="0,1").points())
    assert pts == again
    # the same draws at every grid value and seed
    a = np.array([p["sma1.af_c"] for p in pts if p["ambient"] == 20 and p["seed"] == 0])
    b = np.array([p["sma1.af_c"] for p in pts if p["ambient"] == 28 and p["seed"] == 1])
    np.testing.assert_array_equal(a, b)
    assert abs(a.mean() - 81) < 0.3 and abs(a.std() - 1.5) < 0.25
    u = np.array([p["sma2.af_c"] for p in pts])
    assert u.min() >= 79 and u.max() <= 83
    other = list(build_spec([], ["sma1.af_c=normal(81,1.5)"], WIRES, samples=5,
                            sample_seed=1).points())
    assert [p["sma1.af_c"] for p in other] != [p["sma1.af_c"] for p in pts[:5]]


@pytest.mark.parametrize("grid, vary, samples, seeds, match", [
    (["ambient"], [], None, None, "expected KEY=VALUES"),
    (["ambient=1", "ambient=2"], [], None, None, "twice"),
    (["seed=1,2"], [], None, None, "--seeds"),
    ([], ["ambient=normal(24,1)"], None, None, "--samples"),
    ([], [], 3, None, "without --vary"),
    ([], ["ambient=normal(24,1)"], 0, None, "positive"),
    (["ambient=20"], ["ambient=normal(24,1)"], 2, None, "already swept"),
    ([], [], None, "1,1", "twice"),
    (["ambient=22,23,22"], [], None, None, "the value 22 is given twice"),
    (["ambient=22,22.0"], [], None, None, "given twice"),
    (["sma1.af_c=[80, 81, 80.0]"], [], None, None, "given twice"),
    (["rig.pulse=true,true"], [], None, None, "the value true is given twice"),
    (["x=2026-12-18,2026-12-18"], [], None, None, 'the value "2026-12-18" is given twice'),
    ([], [], None, "-1", "integers"),
])
def test_bad_specs_are_refused(grid, vary, samples, seeds, match):
    with pytest.raises(SweepError, match=match):
        build_spec(grid, vary, WIRES, samples, seeds)


def test_values_that_only_look_alike_are_distinct_points():
    """true and 1 are different recipe values (YAML), 3:6:0.5 never repeats itself."""
    spec = build_spec(["rig.pulse=true,1", "ambient=3:6:0.5"], [], WIRES)
    assert spec.grid[0][1] == (True, 1) and len(list(spec.points())) == 2 * 7
