"""Reference generators: values at known times, ends, peaks, CSV tables."""

import pytest

from smarig.control import references as R
from smarig.errors import RecipeError
from smarig.runner.closed_loop import read_table_csv


def test_step_and_ramp():
    s = R.step(1.4, 60.0, start_s=5.0)
    assert [s(t) for t in (0, 4.99, 5.01, 64.9, 65.01)] == pytest.approx([0, 0, 1.4, 1.4, 0])
    assert s.end_s == pytest.approx(65.0) and s.peak_mm == 1.4
    r = R.ramp(1.4, 30.0, 30.0, start_s=5.0)
    assert r(20.0) == pytest.approx(0.7) and r(40.0) == pytest.approx(1.4) and r(66.0) == 0.0


def test_square_triangle_staircase_sine():
    q = R.square(1.2, 80.0, cycles=2, low=0.2, start_s=5.0)
    assert q(10) == pytest.approx(1.2) and q(50) == pytest.approx(0.2) and q(90) == pytest.approx(1.2)
    assert q(170) == 0.0 and q.end_s == pytest.approx(165.0)
    lo = R.square(1.2, 80.0, cycles=2, low=0.2, start_s=5.0, first="low")
    assert lo(10) == pytest.approx(0.2) and lo(50) == pytest.approx(1.2) and lo(90) == pytest.approx(0.2)
    assert lo(164) == pytest.approx(1.2) and lo(166) == 0.0 and lo.end_s == pytest.approx(165.0)
    assert R.from_fields("square", level_mm=1.2, low_mm=0.2, period_s=80.0, first="low")(10) == 0.2
    with pytest.raises(ValueError, match="first must be"):
        R.square(1.2, 80.0, first="middle")
    tr = R.triangle(1.0, 20.0, cycles=1, start_s=0.0)
    assert tr(5.0) == pytest.approx(0.5) and tr(10.0) == pytest.approx(1.0) and tr(15.0) == pytest.approx(0.5)
    st = R.staircase(1.2, 3, 10.0, start_s=0.0)
    assert [st(t) for t in (5, 15, 25, 35, 45, 55)] == pytest.approx([0.4, 0.8, 1.2, 0.8, 0.4, 0.0])
    sn = R.sine(0.7, 0.5, 40.0, cycles=1, start_s=0.0)
    assert sn(10.0) == pytest.approx(1.2, abs=0.01) and sn(30.0) == pytest.approx(0.2, abs=0.01)


def test_from_fields_names_what_is_missing():
    with pytest.raises(ValueError, match="step reference"):
        R.from_fields("step", level_mm=1.0)
    with pytest.raises(ValueError, match="unknown reference kind"):
        R.from_fields("zigzag")


def test_csv_table(tmp_path):
    f = tmp_path / "ref.csv"
    f.write_text("t_s,mm\n0,0\n10,0.5\n20,0.5\n30,0\n")
    ts, vs = read_table_csv(f)
    ref = R.table(ts, vs, start_s=5.0)
    assert ref(10.0) == pytest.approx(0.25) and ref(20.0) == pytest.approx(0.5) and ref(40) == 0
    f.write_text("0,0\n10,x\n")
    with pytest.raises(RecipeError, match=r"ref.csv:2: expected two numbers"):
        read_table_csv(f)
    f.write_text("0,0\n10,1\n5,0\n")
    with pytest.raises(RecipeError, match="must not decrease"):
        read_table_csv(f)


def test_staircase_with_inner_reversals_and_sine_phase():
    st = R.staircase(0.0, 1, 10.0, start_s=0.0, levels=[0.2, 0.6, 0.4, 0.5, 0.3])
    assert [st(t) for t in (5, 15, 25, 35, 45, 55)] == pytest.approx([0.2, 0.6, 0.4, 0.5, 0.3, 0.0])
    assert st.peak_mm == pytest.approx(0.6) and st.end_s == pytest.approx(50.0)
    fs = R.from_fields("staircase", step_s=10.0, levels_mm=[0.2, 0.6], start_s=0.0)
    assert fs(15) == pytest.approx(0.6)
    sn = R.sine(0.4, 0.3, 100.0, cycles=2, start_s=5.0, phase_deg=-90)
    assert sn(5.0 + 1e-6) == pytest.approx(0.1, abs=1e-3)  # starts at its trough
    assert sn(55.0) == pytest.approx(0.7, abs=1e-3) and sn(155.0) == pytest.approx(0.7, abs=1e-3)
    assert sn(205.0 - 1e-6) == pytest.approx(0.1, abs=1e-3) and sn(206.0) == 0.0


def test_recipe_staircase_levels_validate():
    from smarig.recipe.closed_loop import RefCfg, reference_of

    r = RefCfg(kind="staircase", step_s=20.0, levels_mm=[0.2, 0.5, 0.35])
    assert r.peak_mm() == pytest.approx(0.5) and reference_of(r)(30.0) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="staircase reference needs"):
        RefCfg(kind="staircase", levels_mm=[0.2, 0.5])
