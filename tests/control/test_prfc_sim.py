"""PRFC end to end on the simulated rig, against binary control of the same wires.

Phase resistances are identified at test time from binary runs on sim://
(``smarig identify``'s code), so the tests follow the plant as it is calibrated.
The tests print the measured figures (docs/prfc.md quotes them).
"""

from __future__ import annotations

import numpy as np
import pytest
from harness import run_closed_loop
from prfc_runs import controller, held_levels, hold_stats, long_holds
from sim_runs import CONFIGS, binary_run, cycles_of, identify_wires, phase_override, run

from smarig.recipe import load_recipe
from smarig.runner.loop import complete_sim_url

WIRES = ("sma1", "sma2")
THESIS_HEAT_S = {"sma1": 5, "sma2": 3}  # thesis chapter 3; configs/prfc.yaml heating.heat_s_per_wire


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("prfc")
    ident = identify_wires(tmp)
    ov = phase_override(ident)
    prfc = run(CONFIGS / "prfc.yaml", tmp / "prfc", [ov])
    # The baseline: binary control at the thesis's heating times (5 s SMA1, 3 s SMA2), the
    # heating times of configs/prfc.yaml. identify refuses SMA2's 3 s loop on the
    # simulated wire (its R still falls at heating off) and takes 3.5 s for the phase
    # resistances; the comparison stays at the thesis's 3 s (docs/prfc.md).
    binary = {}
    for w, (hs, r, _) in ident.items():
        if hs != THESIS_HEAT_S[w]:
            r = binary_run(w, THESIS_HEAT_S[w], tmp / f"baseline_{w}")
        binary[w] = cycles_of(r)[w][0].figures
    return {"ident": ident, "override": ov, "prfc": prfc, "cycles": cycles_of(prfc),
            "binary": binary}


@pytest.fixture(scope="module")
def tuned(chain):
    """Ground-truth PRFC run in the in-process rig (5 cycles) with the identified values."""
    return run_closed_loop(controller([chain["override"]]), duration_s=1500)


@pytest.mark.slow
def test_every_cycle_is_recorded_and_analysed(chain):
    kinds = [(e["wire"], e["kind"]) for e in chain["prfc"].events]
    for w in WIRES:
        for kind in ("heat_on", "heat_off", "hold", "release"):
            assert kinds.count((w, kind)) == 5, (w, kind)
        assert len(chain["cycles"][w]) >= 4, f"{w}: analysed {len(chain['cycles'][w])} of 5"
    assert not [k for _, k in kinds if k == "cut"]
    st = chain["prfc"].col("sma1_state")
    assert {"martensite", "heating", "settling", "holding", "released"} <= set(st)


@pytest.mark.slow
def test_release_s_comes_from_the_release_events(chain):
    for w in WIRES:
        rel = sorted(float(e["t_s"]) for e in chain["prfc"].events
                     if e["wire"] == w and e["kind"] == "release")
        for c in chain["cycles"][w]:
            assert min(abs(c.figures.release_s - r) for r in rel) < 1e-6


@pytest.mark.slow
def test_latency_after_release_at_most_4_s_against_binary(chain):
    for w in WIRES:
        t_cd = [c.figures.T_cd_s for c in chain["cycles"][w]]
        assert max(t_cd) <= 4.0, (w, t_cd)
        assert chain["binary"][w].T_cd_s - max(t_cd) >= 8.0, (w, chain["binary"][w].T_cd_s)


def _means(chain):
    """Per wire: binary cycle, mean PRFC cycle, latency-free bound T_ab + T_bc + T_df.

    Each wire's last cycle is left out: no heating follows it, so the analysis
    window runs on past the other wire's final release, whose extension then
    mixes into this tail (docs/prfc.md)."""
    out = {}
    for w in WIRES:
        b = chain["binary"][w]
        cyc = float(np.mean([c.figures.cycle_s for c in chain["cycles"][w][:-1]]))
        out[w] = (b.cycle_s, cyc, b.T_ab_s + b.T_bc_s + b.T_df_s)
    return out


@pytest.mark.slow
def test_cycle_time_at_least_20_percent_shorter_than_binary(chain):
    m = _means(chain)
    gains = {w: 100 * (b - p) / b for w, (b, p, _) in m.items()}
    print("PRFC cycle time improvement over binary, %:", gains)
    assert all(g >= 20.0 for g in gains.values()), gains


@pytest.mark.slow
def test_cycle_time_near_the_latency_free_bound(chain):
    m = _means(chain)
    rel = {w: abs(p - bound) / bound for w, (_, p, bound) in m.items()}
    print("PRFC cycle against the latency-free bound T_ab + T_bc + T_df:", rel)
    assert all(r <= 0.10 for r in rel.values()), rel


@pytest.mark.slow
def test_cycle_time_shorter_than_binary(chain):
    for w, (b, p, bound) in _means(chain).items():
        assert p < b - 5.0, (w, b, p)
        assert p < 1.3 * bound, (w, p, bound)


def _handed(tuned):
    # The last release ends the programme right after its catch: not a hand-over.
    return {k: lv[:-1] for k, lv in held_levels(tuned).items()}


@pytest.mark.slow
def test_held_level_does_not_drift_over_five_cycles(tuned):
    # At least five consecutive cycles without drift of the held level beyond 0.05 mm
    # (the measured levels are in docs/prfc.md).
    for k, lv in _handed(tuned).items():
        assert len(lv) >= 4
        assert max(lv) - min(lv) <= 0.05, (k, lv)


@pytest.mark.slow
def test_held_level_stays_near_the_stroke_every_cycle(tuned):
    # Regression guard: a hold that lost its wire would hand over near 0 mm.
    for k, lv in _handed(tuned).items():
        assert len(lv) >= 4
        assert max(lv) - min(lv) <= 0.15 and min(lv) > 0.5, (k, lv)


@pytest.mark.slow
def test_no_wire_heats_while_another_heats_and_one_is_held(tuned):
    for st in tuned.states:
        assert sum(s == "heating" for s in st) <= 1
        assert sum(s in ("settling", "holding") for s in st) <= 1


def _first_hold(run_data, wire, r_ms, window_s=60.0):
    """R error against R_ms and displacement drift over window_s from when the wire's first
    hold reached its final reference (the other wire is still cold: the displacement is
    the held wire's)."""
    t = run_data.t
    st = np.asarray(run_data.col(f"{wire}_state"))
    ref = np.asarray(run_data.col(f"{wire}_r_ref_ohm"), dtype=float)
    held = np.nonzero(st == "holding")[0]
    first = held[: np.argmax(np.diff(np.r_[held, held[-1] + 2]) > 1) + 1]  # the first hold
    at = first[np.isclose(ref[first], ref[first[-1]])]  # its final reference reached
    t0 = t[at[0]]
    m = (t >= t0) & (t <= t0 + window_s)
    assert np.all(st[m] == "holding") and t[m][-1] - t0 >= window_s - 0.1
    e = np.asarray(run_data.col(f"{wire}_r_ohm"))[m] - r_ms
    d = np.asarray(run_data.col("disp_mm"))[m]
    return float(1e3 * np.sqrt(np.mean(e**2))), float(d.max() - d.min())


@pytest.fixture(scope="module")
def holds(chain, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("holds")
    out = {}
    for first, second in (("sma1", "sma2"), ("sma2", "sma1")):
        r = run(CONFIGS / "prfc.yaml", tmp / first, [chain["override"], "controller.cycles=1",
                "controller.dwell_s=75", f"controller.order=[{first}, {second}]"])
        out[first] = _first_hold(r, first, chain["ident"][first][2].r_ms_ohm)
    return out


@pytest.mark.slow
def test_held_60_s_without_extending_far(holds):
    # Regression guard: a hold that lost its grip extends by the whole stroke (0.8 mm).
    for w, (_, drift) in holds.items():
        assert drift < 0.1, (w, drift)


@pytest.mark.slow
def test_held_60_s_drift_below_0_03_mm(holds):
    assert max(d for _, d in holds.values()) < 0.03, holds


@pytest.mark.slow
def test_held_60_s_within_3_mohm_rms(holds):
    # The measured RMS per wire and plant seed is in docs/prfc.md. It hinges on identify
    # reading R_ms from a local fit, not one filtered sample (docs/analysis.md).
    print("60 s holds (RMS from R_ms mOhm, drift mm):", holds)
    assert max(rms for rms, _ in holds.values()) <= 3.0, holds


@pytest.mark.slow
def test_thesis_findings_p_alone_extends_too_much_ki_overheats(chain):
    """In-process rig with true temperature and contraction: the tuned hold against
    proportional gain alone (thesis Kp = 500) and against a large integral gain."""
    base = [chain["override"]]
    runs = {}
    for name, ov in {
        "tuned": [],
        # The thesis's structure for the two counter-examples: the PI on R for the
        # whole hold (mode catch), no learned ceiling.
        "p_only": ["controller.hold.mode=catch", "controller.hold.kp=500", "controller.hold.ki=0",
                   "controller.hold.ceiling_factor=0", "controller.hold.max_duty=255"],
        "hot": ["controller.hold.mode=catch", "controller.hold.ki=20000",
                "controller.hold.ceiling_factor=0",
                "controller.hold.max_duty=255"],
    }.items():
        tr, ph = long_holds([*base, *ov], cycles=1)
        runs[name] = (tr, ph, hold_stats(tr, ph))
    tuned = [h for h in runs["tuned"][2] if h.wire == 0]
    weak = [h for h in runs["p_only"][2] if h.wire == 0]
    assert tuned and weak
    assert weak[0].contraction_drift_mm > max(0.05, 2 * tuned[0].contraction_drift_mm)
    hot = runs["hot"][0]
    a = hot.arrays()
    held = np.array([s[0] == "holding" for s in hot.states])
    assert a["temp"][held, 0].max() > tuned[0].t_max_c + 10.0


def test_the_same_recipe_runs_on_a_real_port():
    loaded = load_recipe(CONFIGS / "prfc.yaml")
    assert complete_sim_url("/dev/ttyACM0", loaded) == "/dev/ttyACM0"
    assert complete_sim_url("sim://", loaded).startswith("sim://?wires=sma1%2Csma2") or \
        "wires=sma1,sma2" in complete_sim_url("sim://", loaded)
