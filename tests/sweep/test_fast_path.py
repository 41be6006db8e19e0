"""The sweeps' in-process fast path against sim:// (the same rig through the runner)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from smarig.analysis.runs import analyze_run
from smarig.recipe import load_recipe
from smarig.sweep.point import SIM_PATHS, SimSettings

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
COUNTS = ("_c1", "_c2", "_c3", "disp_counts", "load_counts")


def _pair(tmp_path_factory, recipe, mode, duration, seed=1, overrides=()):
    loaded = load_recipe(CONFIGS / recipe, mode=mode,
                         overrides=[f"duration_s={duration}", *overrides])
    st = SimSettings(port={"seed": seed},
                     wires=tuple((w.name, w.preset or w.name, {}) for w in loaded.recipe.rig.wires))
    out = {}
    for path in ("port", "fast"):
        out[path] = SIM_PATHS[path](loaded, st, tmp_path_factory.mktemp(f"{mode}_{path}"))
    return out["port"], out["fast"]


def _aligned(a, b):
    ma, mb = a.col("device_ms"), b.col("device_ms")
    assert np.array_equal(ma, mb), "the two records do not hold the same device ticks"
    return a, b


def _count_diff(a, b):
    worst = {}
    for c in a.columns:
        if c.endswith(COUNTS) or c in COUNTS:
            worst[c] = float(np.nanmax(np.abs(a.columns[c] - b.columns[c])))
    return worst


def _figures(run):
    keys = ("T_ab_s", "T_bc_s", "T_cd_s", "T_df_s", "cycle_s")
    return [(c["wire"], [c[k] for k in keys]) for c in analyze_run(run)["cycles"]]


@pytest.fixture(scope="module")
def prfc(tmp_path_factory):
    return _pair(tmp_path_factory, "prfc.yaml", "prfc", 300)


@pytest.fixture(scope="module")
def prdfc(tmp_path_factory):
    return _pair(tmp_path_factory, "prdfc_step.yaml", "prdfc", 200)


@pytest.mark.slow
def test_binary_frames_are_the_ports(tmp_path_factory):
    port, fast = _pair(tmp_path_factory, "binary.yaml", "binary", 60)
    a, b = _aligned(port.run, fast.run)
    assert fast.summary["status"] == port.summary["status"] == "success"
    for c in a.columns:
        if a.columns[c].dtype.kind in "fi":
            np.testing.assert_array_equal(a.columns[c], b.columns[c], err_msg=c)


@pytest.mark.slow
def test_prfc_frames_and_figures_match_the_port(prfc):
    port, fast = prfc
    a, b = _aligned(port.run, fast.run)
    assert max(_count_diff(a, b).values()) <= 1  # within the ADC quantisation
    fa, fb = _figures(a), _figures(b)
    assert len(fa) == len(fb) >= 4
    for (wa, xa), (wb, xb) in zip(fa, fb, strict=True):
        assert wa == wb
        np.testing.assert_allclose(xa, xb, atol=0.05)
    assert fast.truth.keys() == port.truth.keys()
    assert [e["kind"] for e in a.events if e["kind"] != "safe_stop"] == \
        [e["kind"] for e in b.events if e["kind"] != "safe_stop"]


@pytest.mark.slow
def test_prdfc_frames_match_the_port_within_the_adc_step(prdfc):
    port, fast = prdfc
    a, b = _aligned(port.run, fast.run)
    assert max(_count_diff(a, b).values()) <= 2
    ea = a.col("disp_mm") - a.col("ref_mm")
    eb = b.col("disp_mm") - b.col("ref_mm")
    m = np.isfinite(ea) & np.isfinite(eb)
    rms_a, rms_b = np.sqrt(np.mean(ea[m] ** 2)), np.sqrt(np.mean(eb[m] ** 2))
    assert rms_b == pytest.approx(rms_a, abs=0.005)


def test_fast_path_falls_back_to_the_port_for_what_it_does_not_cover():
    from smarig.sweep.fast import covers

    assert covers(SimSettings(port={"seed": 1, "ambient": 24}, wires=()))
    assert not covers(SimSettings(port={"firmware": "legacy"}, wires=()))
    assert not covers(SimSettings(port={"realtime": 1}, wires=()))
    assert not covers(SimSettings(port={"vanish_s": 5.0}, wires=()))


@pytest.mark.slow
def test_in_memory_record_is_the_written_one(tmp_path_factory, prfc):
    from smarig.sweep.fast import simulate_fast

    port, fast = prfc
    loaded = load_recipe(CONFIGS / "prfc.yaml", mode="prfc", overrides=["duration_s=300"])
    st = SimSettings(port={"seed": 1},
                     wires=tuple((w.name, w.preset or w.name, {}) for w in loaded.recipe.rig.wires))
    mem = simulate_fast(loaded, st, tmp_path_factory.mktemp("mem"), record=False)
    assert not (mem.run.path / "frames.csv").exists()  # nothing written
    a, b = fast.run, mem.run
    assert list(a.columns) == list(b.columns)
    for c in a.columns:
        if a.columns[c].dtype.kind == "f":
            np.testing.assert_allclose(b.columns[c], a.columns[c], rtol=2e-6, atol=0, err_msg=c)
        else:
            assert list(a.columns[c]) == list(b.columns[c]), c
    assert [(e["kind"], e["t_s"]) for e in a.events] == [(e["kind"], e["t_s"]) for e in b.events]
    fa, fb = _figures(a), _figures(b)
    assert len(fa) == len(fb)
    for (wa, xa), (wb, xb) in zip(fa, fb, strict=True):
        assert wa == wb
        np.testing.assert_allclose(xa, xb, atol=1e-3)


def test_the_fast_paths_frame_has_a_frames_fields():
    """The object the fast path hands FrameProcessor.step names exactly a Frame's fields."""
    from dataclasses import fields

    from smarig.sweep.fast import _FrameFields
    from smarig.types import Frame

    assert _FrameFields.__slots__ == tuple(f.name for f in fields(Frame))


def test_without_the_pulse_the_python_emulation_gives_the_ports_frames(tmp_path_factory):
    """The measurement pulse off: the compiled board does not cover it (the taps then
    depend on the PWM phase draws), and the fast path runs the Python emulation instead."""
    from smarig.sim.fastboard import covers as board_covers
    from smarig.sim.protocol_sim import Serial as SimSerial
    from smarig.sim.protocol_sim import build_device

    assert not board_covers(build_device(SimSerial().from_url("sim://?pulse=0&settle_s=0")))
    port, fast = _pair(tmp_path_factory, "binary.yaml", "binary", 30, seed=2,
                       overrides=["rig.pulse=false"])
    a, b = _aligned(port.run, fast.run)
    for run in (a, b):  # no frame was read during a pulse (Flags.PULSE)
        assert not (run.col("flags").astype(int) & 2).any()
    # within the ADC quantisation (the laser differs by one count in about 2 % of the
    # frames: the same with the fast path as it was before the compiled board)
    assert max(_count_diff(a, b).values()) <= 1
    for c in ("sma1_duty", "sma1_duty_cmd", "flags"):
        np.testing.assert_array_equal(a.col(c), b.col(c), err_msg=c)
    # the recorded hello is the board's reply as the runner got it on sim://: before the
    # runner's start-up commands, so its power-up pulse (on), not the recipe's (off)
    assert fast.run.meta["hello"] == port.run.meta["hello"]
    assert port.run.meta["hello"]["pulse"] is True


def test_six_digit_rounding_is_the_plain_formula_to_the_last_bit():
    """The in-memory record's 6-digit rounding (its powers of ten from a table of the
    few exponents a column has) gives the plain formula's numbers exactly, and the
    numbers frames.csv's %.6g keeps for ordinary values; zeros, nan and inf pass as they are."""
    from smarig.sweep.fast import _six_digits

    rng = np.random.default_rng(3)
    a = np.concatenate([rng.normal(0, 1, 2000) * 10.0 ** rng.integers(-12, 12, 2000),
                        [0.0, -0.0, np.nan, np.inf, -np.inf, 1e-300, 5e-324, 1.7e308, 123456.5]])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        mag = np.floor(np.log10(np.abs(a)))
        mag[~np.isfinite(mag)] = 0.0
        scale = 10.0 ** (5.0 - mag)
        plain = np.where(np.isfinite(a) & (a != 0.0), np.round(a * scale) / scale, a)
    got = _six_digits(a)
    assert got.tobytes() == plain.tobytes()
    ordinary = np.isfinite(a) & (np.abs(a) > 1e-200) & (np.abs(a) < 1e200)
    assert np.allclose(got[ordinary], [float(f"{x:.6g}") for x in a[ordinary]], rtol=1e-15, atol=0)
    assert _six_digits(np.array([])).size == 0
