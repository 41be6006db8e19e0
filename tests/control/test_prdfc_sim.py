"""PRDFC against the traditional displacement PI on sim://, with phase resistances
identified at test time; bumpless hand-overs; the held wire; recipe warnings."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from harness import run_closed_loop
from sim_runs import CONFIGS, identify_wires, phase_override, run

from smarig.analysis.tracking import tracking_figures
from smarig.control import Sample
from smarig.control.pi import PIGains
from smarig.control.prdfc import PRDFCController, PRDFCSettings
from smarig.control.prfc import PhaseResistances
from smarig.control.references import step
from smarig.errors import RecipeError
from smarig.recipe import load_recipe
from smarig.record import read_run
from smarig.runner.loop import Runner
from smarig.runner.modes import build_controller

KINDS = ("step", "ramp", "square")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("prdfc")
    ident = identify_wires(tmp)
    ov = phase_override(ident)
    out = {"override": ov, "ident": ident}
    for k in KINDS:
        for mode in ("prdfc", "displacement"):
            r = run(CONFIGS / f"{mode}_{k}.yaml", tmp / f"{mode}_{k}", [ov])
            out[mode, k] = (r, tracking_figures(r.t, r.col("disp_mm"), r.col("ref_mm")))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_tracking_within_1_5_times_the_traditional_rmse(runs, kind):
    # Measured (docs/prdfc.md, seed 0, SMA2 recalibrated): ratios 1.23 / 1.36 / 0.92.
    p, d = runs["prdfc", kind][1], runs["displacement", kind][1]
    assert p.rmse_mm <= 1.5 * d.rmse_mm, (kind, p.rmse_mm, d.rmse_mm)


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_prdfc_finishes_cooling_earlier(runs, kind):
    # docs/prdfc.md: the step's margin is the thinnest (2.1-8.4 s over seeds 0-3: SMA2,
    # released hot in both methods, ends the cooling), so it must beat the traditional
    # loop by the smallest margin measured over those seeds; ramp and square by 5 s.
    p, d = runs["prdfc", kind][1], runs["displacement", kind][1]
    assert p.cooling_done_s is not None, p.cooling_error
    d_done = d.cooling_done_s if d.cooling_done_s is not None else np.inf
    margin = 2.0 if kind == "step" else 5.0
    assert p.cooling_done_s < d_done - margin, (kind, p.cooling_done_s, d.cooling_done_s)


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_hand_overs_are_bumpless(runs, kind):
    r = runs["prdfc", kind][0]
    loaded = load_recipe(CONFIGS / f"prdfc_{kind}.yaml")
    kp, ki = loaded.controller.gains.kp, loaded.controller.gains.ki
    t = r.t
    e = np.asarray(r.col("ref_mm"), float) - np.asarray(r.col("disp_mm"), float)
    hand = [ev for ev in r.events if ev["kind"] in ("handover", "release")]
    assert any(ev["kind"] == "handover" for ev in hand)
    for ev in hand:
        i = int(np.searchsorted(t, float(ev["t_s"]) - 1e-9))
        dt = t[i] - t[i - 1]
        for w in r.wires:
            cmd = np.asarray(r.col(f"{w}_duty_cmd"), float)
            jump = abs(cmd[i] - cmd[i - 1])
            if w == ev["wire"]:
                # The wire leaving (or re-entering) the displacement loop: its own
                # duty ramps down over handover_s, or its loop starts from its duty.
                allowed = (cmd[i - 1] / (loaded.controller.handover_s * 20) + kp * abs(e[i] - e[i - 1])
                           + ki * abs(e[i]) * dt + 1.0)
            else:
                # A wire taking the loop over starts from its duty: the step is the
                # PI's answer to the error at hand (P on e, I over one sample).
                allowed = kp * abs(e[i]) + ki * abs(e[i]) * dt + 1.0
            assert jump <= allowed, (kind, ev, w, cmd[i - 1], cmd[i], allowed)


@pytest.mark.slow
def test_square_wave_hands_over_and_releases_each_period(runs):
    kinds = [(ev["wire"], ev["kind"]) for ev in runs["prdfc", "square"][0].events]
    assert kinds.count(("sma1", "handover")) == 3
    assert kinds.count(("sma1", "hold")) >= 2


@pytest.fixture(scope="module", params=(1, 2, 3))
def held_step(runs, request):
    """In-process rig (true contraction per wire), PRDFC step: SMA1's contraction while held
    (noise seeds 1-3)."""
    loaded = load_recipe(CONFIGS / "prdfc_step.yaml", overrides=[runs["override"]])
    tr = run_closed_loop(build_controller(loaded), duration_s=160, seed=request.param)
    a = tr.arrays()
    held = np.array([s[0] == "holding" for s in tr.states])
    assert held.sum() > 20 * 20  # held for more than 20 s while SMA2 tracks
    t0 = a["t"][held][0]
    return a["t"][held] - t0, a["contraction"][held, 0], loaded.controller.hold.learn_s


@pytest.mark.slow
def test_held_wire_drifts_less_than_0_05_mm_while_the_other_tracks(held_step):
    # Measured: 0.010, 0.023, 0.029 mm at seeds 1-3 (0.049-0.057 without hold_start_duty).
    _, c, _ = held_step
    assert c.max() - c.min() < 0.05, (c.min(), c.max())


@pytest.mark.slow
def test_held_wire_is_steady_after_the_catch(held_step):
    t, c, learn_s = held_step
    after = c[t >= learn_s]  # per-seed figures in docs/prdfc.md
    assert after.max() - after.min() < 0.02, (after.min(), after.max())


@pytest.mark.slow
def test_validate_warns_when_a_part_exceeds_the_stroke(runs):
    stroke = runs["ident"]["sma1"][2].stroke_mm
    loaded = load_recipe(CONFIGS / "prdfc_step.yaml",
                         overrides=[runs["override"], f"controller.parts_mm={{sma1: {stroke + 0.2}}}"])
    w = loaded.controller.warnings()
    assert any(m.startswith("sma1: part") and f"{stroke:.3f}" in m for m in w), w
    loaded = load_recipe(CONFIGS / "prdfc_step.yaml",
                         overrides=[runs["override"], "controller.reference.level_mm=2.5"])
    w = loaded.controller.warnings()
    assert any("2.500 mm" in m and "sma2" in m for m in w), w
    assert not load_recipe(CONFIGS / "prdfc_step.yaml", overrides=[runs["override"]]).controller.warnings()


def test_recipe_errors_name_the_key():
    ph = {"sma1": {"r_mf_ohm": 1.5, "r_as_ohm": 1.53, "r_af_ohm": 1.47, "r_ms_ohm": 1.46},
          "sma2": {"r_mf_ohm": 1.4, "r_as_ohm": 1.44, "r_af_ohm": 1.38, "r_ms_ohm": 1.34}}
    # without the rig fragment nothing completes the corners: the stroke is asked for
    data = yaml.safe_load((CONFIGS / "prdfc_step.yaml").read_text())
    data.pop("include", None)
    data["controller"]["phase_resistances"] = ph
    with pytest.raises(RecipeError, match=r"phase_resistances.sma1.stroke_mm: needed"):
        load_recipe(None, mode="prdfc", data=data)
    # with it, a wire given in part (its corners) takes the rest (the stroke) from it
    part = load_recipe(CONFIGS / "prdfc_step.yaml",
                       overrides=["controller.phase_resistances=" + json.dumps(ph)])
    assert part.controller.phase_resistances["sma1"].r_ms_ohm == 1.46
    assert part.controller.phase_resistances["sma1"].stroke_mm > 0.5
    with pytest.raises(RecipeError, match=r"duration_s: 50 s ends before the reference"):
        load_recipe(CONFIGS / "prdfc_step.yaml", overrides=["duration_s=50"])
    with pytest.raises(RecipeError, match=r"hold_start_duty: unknown wire\(s\) sma3"):
        load_recipe(CONFIGS / "prdfc_step.yaml", overrides=["controller.hold_start_duty={sma3: 20}"])
    with pytest.raises(RecipeError, match=r"hold.max_duty_per_wire: unknown wire\(s\) smaII"):
        load_recipe(CONFIGS / "prdfc_step.yaml", overrides=["controller.hold.max_duty_per_wire={smaII: 20}"])
    with pytest.raises(RecipeError, match=r"a step reference needs duration_s"):
        load_recipe(CONFIGS / "displacement_step.yaml",
                    overrides=["controller.reference={kind: step, level_mm: 1.0}"])


SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def square_seeds(runs, tmp_path_factory):
    """The square recipes on sim:// with other noise and jitter seeds (the runs above: seed 0)."""
    tmp = tmp_path_factory.mktemp("prdfc_seeds")
    out = {}
    for seed in SEEDS:
        for mode in ("prdfc", "displacement"):
            loaded = load_recipe(CONFIGS / f"{mode}_square.yaml", overrides=[runs["override"]])
            res = Runner(loaded, f"sim://?ambient=24&seed={seed}", tmp / f"{mode}_{seed}",
                         command_line=["test"]).run()
            assert res.status == "success", res.reason
            r = read_run(tmp / f"{mode}_{seed}")
            out[mode, seed] = tracking_figures(r.t, r.col("disp_mm"), r.col("ref_mm"))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_square_floors_hold_on_other_seeds(square_seeds, seed):
    # Measured: ratios 0.84 / 0.96 / 0.91, earlier by 11.4 / 8.6 / 11.5 s (seeds 1-3).
    p, d = square_seeds["prdfc", seed], square_seeds["displacement", seed]
    assert p.rmse_mm <= 1.5 * d.rmse_mm, (seed, p.rmse_mm, d.rmse_mm)
    assert p.cooling_done_s is not None and d.cooling_done_s is not None, (p, d)
    assert p.cooling_done_s < d.cooling_done_s - 5.0, (seed, p.cooling_done_s, d.cooling_done_s)


def _handovers(loaded):
    tr = run_closed_loop(build_controller(loaded), duration_s=80, stop_when_done=False)
    return [ev for ev in tr.events if ev["kind"] == "handover"], tr


@pytest.mark.slow
def test_proportional_loop_hands_over(runs):
    """Ki = 0: tracking the reference (approach: reference) reaches the part's end and hands
    over; capped at the part's end (approach: part_end) the P loop settles short of it."""
    base = [runs["override"], "controller.gains.ki=0"]
    hv, tr = _handovers(load_recipe(CONFIGS / "prdfc_step.yaml", overrides=base))
    assert len(hv) == 1 and hv[0]["wire"] == 0, hv
    a = tr.arrays()
    late = (a["t"] > 40) & (a["t"] < 65)  # SMA2 tracks the rest of the 1.4 mm with P alone
    assert np.all(np.abs(a["disp"][late] - 1.4) < 0.1), (a["disp"][late].min(), a["disp"][late].max())
    hv, tr = _handovers(load_recipe(CONFIGS / "prdfc_step.yaml",
                                    overrides=[*base, "controller.approach=part_end"]))
    assert hv == [], hv
    a = tr.arrays()
    assert np.max(a["disp"][a["t"] < 65]) < 0.825 - 0.01


def _sample(t, r1, disp):
    return Sample(t, (r1, 1.40), (r1, 1.40), disp, 3.3, (0, 0))


def test_catch_waits_for_a_fall_of_r_after_the_ramp_down():
    """A rise of R with no fall before it (the ramp-down's heat still arriving) is not the
    martensite start; the fall then the turn is."""
    ph = PhaseResistances(1.514, 1.533, 1.475, 1.465, 0.875)
    s = PRDFCSettings(reference=step(1.4, 60.0, start_s=0.0), parts_mm=(0.8, 0.8),
                      phase=(ph, ph), disp_gains=PIGains(1000, 300), hold_gains=PIGains(4000, 200),
                      handover_s=1.0, hold_start_duty=(22.0, float("nan")))
    c = PRDFCController(s)
    t = 0.0
    c.update(_sample(t, 1.50, 0.0))
    t += 0.05
    c.update(_sample(t, 1.48, 0.80))  # part full: hand-over
    assert [e["kind"] for e in c.events()] == ["handover"]
    for r in np.linspace(1.478, 1.486, 60):  # R rising for 3 s after the ramp: no catch
        t += 0.05
        out = c.update(_sample(t, float(r), 0.85))
    assert out.states[0] == "settling"
    for r in np.linspace(1.486, 1.466, 100):  # austenite cooling: R falls
        t += 0.05
        out = c.update(_sample(t, float(r), 0.85))
    assert out.states[0] == "settling"
    for _ in range(100):  # martensite forms: R turns up, the hold catches it
        t += 0.05
        out = c.update(_sample(t, 1.474, 0.84))
        if out.states[0] == "holding":
            break
    assert out.states[0] == "holding", out.states
    hold = [e for e in c.events() if e["kind"] == "hold"]
    assert len(hold) == 1 and "turned up" in hold[0]["detail"], hold
    out = c.update(_sample(t + 0.05, 1.474, 0.84))
    assert out.duties[0] >= 20  # started from hold_start_duty, not from 0
