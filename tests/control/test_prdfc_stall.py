"""PRDFC's stall rule (``stall_s``) on scripted samples: a wire that stops gaining hands
over where it stopped (a wire before the last) or has its loop capped (the last)."""

from __future__ import annotations

import pytest

from smarig.control import Sample
from smarig.control.pi import PIGains
from smarig.control.prdfc import STALL_ARM_S, PRDFCController, PRDFCSettings
from smarig.control.prfc import PhaseResistances
from smarig.control.references import ramp, staircase, step

PH = PhaseResistances(1.514, 1.533, 1.475, 1.465, 0.875)
DT = 0.05


def _ctl(ref, stall_s=1.0, **kw) -> PRDFCController:
    s = PRDFCSettings(reference=ref, parts_mm=(0.8, 0.8), phase=(PH, PH),
                      disp_gains=PIGains(1000, 300), hold_gains=PIGains(4000, 200),
                      handover_s=1.0, stall_s=stall_s, stall_mm=0.01, **kw)
    return PRDFCController(s)


def _run(c, disp_of, t0=0.0, t1=10.0):
    """Feed samples whose displacement is ``disp_of(t)``; returns the outputs."""
    out, t = [], t0
    while t < t1 - 1e-9:
        out.append((t, c.update(Sample(t, (1.50, 1.40), (1.50, 1.40), disp_of(t), 3.3, (0, 0)))))
        t = round(t + DT, 10)
    return out


def _kinds(c):
    return [(e["wire"], e["kind"]) for e in c.events()]


def test_a_wire_that_stops_short_of_its_part_hands_over_where_it_stopped():
    # a ramp to 1.4 mm in 20 s; the first wire follows it 0.015 mm behind (its loop
    # heating it) to 0.7 mm, then gives no more
    c = _ctl(ramp(1.4, 20.0, 10.0, start_s=0.0))
    outs = _run(c, lambda t: min(1.4 * t / 20.0 - 0.015, 0.7), t1=20.0)
    assert _kinds(c)[:2] == [(0, "stall"), (0, "handover")]
    st = next(e for e in c.events() if e["kind"] == "stall")
    # 0.7 mm is reached at 10.2 s (its last gain of 0.01 mm at 10.1-10.2 s); the rule
    # waits its 1 s with no such gain
    assert 11.1 <= st["t_s"] <= 11.3, st
    assert "0.700 mm" in st["detail"]
    assert c.bounds[1] == pytest.approx(0.7) and c.bounds[2] == pytest.approx(1.5)
    t, o = outs[-1]
    assert o.states == ("settling", "tracking")


def test_a_wire_that_reaches_its_part_hands_over_as_before_and_no_stall_is_logged():
    c = _ctl(ramp(1.4, 20.0, 10.0, start_s=0.0))
    _run(c, lambda t: 1.4 * t / 20.0 - 0.015, t1=20.0)
    assert (0, "stall") not in _kinds(c) and (0, "handover") in _kinds(c)
    assert c.bounds[1] == pytest.approx(0.8)


def test_the_dead_time_after_a_start_is_not_a_stall():
    # a step: nothing moves for 2 s (the wire heats to As), then the stroke comes fast;
    # a wire that has not given half its part is not judged
    c = _ctl(step(1.4, 30.0, start_s=0.0))
    _run(c, lambda t: 0.0 if t < 2.0 else min(0.3 * (t - 2.0), 0.85), t1=6.0)
    assert _kinds(c) == [(0, "handover")]  # at the part's end (0.8 mm), no stall first


def test_a_wire_left_unheated_when_asked_again_gets_its_dead_time():
    # the reference sits at 0.5 mm below the wire (at 0.6 mm, extending: its loop gives
    # it nothing), then steps to 1.4 mm: for a dead time as long as the arming the wire
    # gives nothing, then rises; a wire heated all along would have stalled after 1 s
    c = _ctl(staircase(1.4, 2, 10.0, start_s=0.0, levels=(0.5, 1.4)))
    arm = 1.0 + STALL_ARM_S
    _run(c, lambda t: min(0.3 * t, 0.6) if t < 10.0 + arm - 0.1
         else 0.6 + 0.3 * (t - 10.0 - arm + 0.1), t1=16.0)
    assert (0, "stall") not in _kinds(c), c.events()
    assert (0, "handover") in _kinds(c)


def test_the_last_wire_is_capped_where_it_stalls_and_freed_when_the_reference_is_in_reach():
    c = _ctl(step(1.4, 60.0, start_s=0.0), stall_last_s=3.0)
    # the first wire fills its part, the second stops at 1.3 mm while asked for 1.4 mm
    outs = _run(c, lambda t: min(0.4 * t, 0.8) if t < 2.0 else min(0.8 + 0.25 * (t - 2.0), 1.3),
                t1=20.0)
    stalls = [e for e in c.events() if e["kind"] == "stall"]
    assert [e["wire"] for e in stalls] == [1] and "capped" in stalls[0]["detail"]
    capped = [o.duties[1] for t, o in outs if t > stalls[0]["t_s"] + 0.5]
    assert max(capped) <= c._w[1].pi.out_max + 0.5 < 255  # the cap holds
    # the wire comes within reach of the reference again: the cap goes
    _run(c, lambda t: 1.395, t0=20.0, t1=21.0)
    assert not c._w[1].capped and c._w[1].pi.out_max == 255


def test_off_by_default():
    s = PRDFCSettings(reference=ramp(1.4, 20.0, 10.0, start_s=0.0), parts_mm=(0.8, 0.8),
                      phase=(PH, PH), disp_gains=PIGains(1000, 300),
                      hold_gains=PIGains(4000, 200))
    c = PRDFCController(s)
    _run(c, lambda t: min(1.4 * t / 20.0 - 0.015, 0.7), t1=20.0)
    assert (0, "stall") not in _kinds(c) and (0, "handover") not in _kinds(c)


def test_the_recipe_keys_reach_the_controller():
    from pathlib import Path

    from smarig.errors import RecipeError
    from smarig.recipe import load_recipe
    from smarig.runner.modes import build_controller

    rec = Path(__file__).resolve().parents[2] / "configs" / "prdfc_ramp.yaml"
    ctl = build_controller(load_recipe(rec, overrides=["controller.stall_s=1",
                                                       "controller.stall_mm=0.01"]))
    assert isinstance(ctl, PRDFCController)
    assert (ctl.s.stall_s, ctl.s.stall_mm, ctl.s.stall_last_s) == (1.0, 0.01, 3.0)
    assert build_controller(load_recipe(rec)).s.stall_s == 0.0  # off unless asked for
    with pytest.raises(RecipeError, match="stall_mm"):
        load_recipe(rec, overrides=["controller.stall_mm=0"])
