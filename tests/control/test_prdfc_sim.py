"""PRDFC against the traditional displacement PI on sim://, with phase resistances
identified at test time; bumpless hand-overs; the held wire; recipe warnings."""

from __future__ import annotations

import json

import numpy as np
import pytest
from harness import run_closed_loop
from sim_runs import CONFIGS, identify_wires, phase_override, run

from smarig.analysis.tracking import tracking_figures
from smarig.errors import RecipeError
from smarig.recipe import load_recipe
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


@pytest.mark.parametrize("kind", KINDS)
def test_tracking_within_1_5_times_the_traditional_rmse(runs, kind):
    p, d = runs["prdfc", kind][1], runs["displacement", kind][1]
    assert p.rmse_mm <= 1.5 * d.rmse_mm, (kind, p.rmse_mm, d.rmse_mm)


@pytest.mark.parametrize("kind", [
    "step", "ramp",
    pytest.param("square", marks=pytest.mark.xfail(
        strict=False, reason="on sim:// the square's last fall leaves SMA2 hot from tracking; "
        "the shared-duty wires are only partly transformed and cool sooner (docs/prdfc.md)")),
])
def test_prdfc_finishes_cooling_earlier(runs, kind):
    p, d = runs["prdfc", kind][1], runs["displacement", kind][1]
    assert p.cooling_done_s is not None, p.cooling_error
    d_done = d.cooling_done_s if d.cooling_done_s is not None else np.inf
    assert p.cooling_done_s < d_done - 5.0, (kind, p.cooling_done_s, d.cooling_done_s)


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


def test_square_wave_hands_over_and_releases_each_period(runs):
    kinds = [(ev["wire"], ev["kind"]) for ev in runs["prdfc", "square"][0].events]
    assert kinds.count(("sma1", "handover")) == 3
    assert kinds.count(("sma1", "hold")) >= 2


@pytest.fixture(scope="module")
def held_step(runs):
    """In-process rig (true contraction per wire), PRDFC step: SMA1's contraction while held."""
    loaded = load_recipe(CONFIGS / "prdfc_step.yaml", overrides=[runs["override"]])
    tr = run_closed_loop(build_controller(loaded), duration_s=160)
    a = tr.arrays()
    held = np.array([s[0] == "holding" for s in tr.states])
    assert held.sum() > 20 * 20  # held for more than 20 s while SMA2 tracks
    t0 = a["t"][held][0]
    return a["t"][held] - t0, a["contraction"][held, 0], loaded.controller.hold.learn_s


def test_held_wire_drifts_less_than_0_05_mm_while_the_other_tracks(held_step):
    _, c, _ = held_step
    assert c.max() - c.min() < 0.05, (c.min(), c.max())


def test_held_wire_is_steady_after_the_catch(held_step):
    t, c, learn_s = held_step
    after = c[t >= learn_s]
    assert after.max() - after.min() < 0.02, (after.min(), after.max())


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
    with pytest.raises(RecipeError, match=r"phase_resistances.sma1.stroke_mm: needed"):
        load_recipe(CONFIGS / "prdfc_step.yaml",
                    overrides=["controller.phase_resistances=" + json.dumps(ph)])
    with pytest.raises(RecipeError, match=r"duration_s: 50 s ends before the reference"):
        load_recipe(CONFIGS / "prdfc_step.yaml", overrides=["duration_s=50"])
    with pytest.raises(RecipeError, match=r"a step reference needs duration_s"):
        load_recipe(CONFIGS / "displacement_step.yaml",
                    overrides=["controller.reference={kind: step, level_mm: 1.0}"])
