"""The pulse ladder's decisions on scripted stroke curves (pure, no rig)."""

from __future__ import annotations

import numpy as np
import pytest

from smarig.commission.ladder import (
    LadderRules,
    PulseResult,
    candidate,
    decide,
    edge_pulse_s,
    first_pulse_s,
    longest_pulse_s,
)

RULES = LadderRules()


def wire(full_s: float, stroke_mm: float = 0.8, onset_s: float = 1.5, overheat_s: float = 1.5):
    """A scripted wire: stroke grows linearly from onset_s to full_s, then stays; identify
    accepts pulses from full_s - 0.25 s (complete) to full_s + overheat_s."""

    def pulse(h: float) -> PulseResult:
        s = stroke_mm * float(np.clip((h - onset_s) / (full_s - onset_s), 0.0, 1.0))
        major = full_s - 0.25 <= h <= full_s + overheat_s
        return PulseResult(h, s, major, "" if major else "not a major loop")

    return pulse


def ladder(pulse, budget_s: float, rules: LadderRules = RULES, limit: int = 40):
    results: list[PulseResult] = []
    for _ in range(limit):
        d = decide(results, budget_s, rules)
        if d.kind != "next":
            return d, results
        assert all(abs(d.heat_s - r.heat_s) > 1e-9 for r in results), "pulse repeated"
        results.append(pulse(d.heat_s))
    raise AssertionError("the ladder did not end")


def test_longest_pulse_lies_strictly_below_the_budget():
    assert longest_pulse_s(10.0, RULES) == pytest.approx(9.5)
    assert longest_pulse_s(9.7, RULES) == pytest.approx(9.5)
    assert longest_pulse_s(0.5, RULES) == pytest.approx(0.0)


def test_the_first_pulse_is_0_3_of_the_budget_on_the_grid():
    assert first_pulse_s(7.29, RULES) == pytest.approx(2.0)  # sim:// SMA1
    assert first_pulse_s(4.70, RULES) == pytest.approx(1.5)  # sim:// SMA2
    assert first_pulse_s(1.0, RULES) == pytest.approx(0.5)  # at least one grid step
    assert first_pulse_s(9.0, LadderRules(first_s=1.0)) == 1.0


def test_starts_short_and_stops_at_the_shortest_full_stroke_pulse():
    d, results = ladder(wire(full_s=5.0), 10.0)
    assert d.kind == "done"
    assert results[0].heat_s == pytest.approx(3.0)  # 0.3 of the budget, to 0.5 s
    assert d.heat_s == pytest.approx(5.0)
    # the ladder resolved it: the pulse 0.5 s shorter was tried and fell short of 2 %
    assert any(abs(r.heat_s - 4.5) < 1e-9 for r in results)
    # and the rule held: no shorter major pulse within 2 % of the largest stroke
    full = max(r.stroke_mm for r in results)
    assert not [r for r in results if r.heat_s < d.heat_s and r.major
                and r.stroke_mm >= 0.98 * full]


@pytest.mark.parametrize("full_s", [2.0, 3.5, 4.0, 6.5])
def test_finds_the_heating_time_to_half_a_second(full_s):
    d, results = ladder(wire(full_s=full_s), 10.0)
    assert d.kind == "done"
    assert d.heat_s == pytest.approx(full_s, abs=RULES.resolution_s / 2 + 1e-9)
    assert len(results) <= 10


def test_a_wire_needing_more_than_the_budget_stops_and_says_so():
    d, results = ladder(wire(full_s=8.0), 5.0)
    assert d.kind == "budget"
    assert "budget" in d.why and "longer heating" in d.why
    assert max(r.heat_s for r in results) < 5.0


def test_the_edge_pulse_lies_two_samples_under_a_budget_between_rungs():
    assert edge_pulse_s(5.42, RULES) == pytest.approx(5.3)
    assert edge_pulse_s(5.48, RULES) == pytest.approx(5.35)
    # no edge where the grid's top is already as close to the budget
    assert edge_pulse_s(5.52, RULES) == 0.0  # the grid reaches 5.5 s
    assert edge_pulse_s(10.0, RULES) == pytest.approx(9.9)


def test_a_wire_whose_stroke_ends_between_the_rungs_is_tried_at_the_budgets_edge():
    # full stroke at 5.05 s, budget 5.42 s: the grid's 5 s grew over 4.5 s, 5.5 s is over
    # the budget; the edge pulse (5.3 s) shows the stroke has stopped growing, and 5 s,
    # within 2 % of it, is kept (the sim:// node SMA1: 0.877 mm at 5 s and at 5.3 s)
    d, results = ladder(wire(full_s=5.05, onset_s=1.5), 5.42)
    assert d.kind == "done", d.why
    assert max(r.heat_s for r in results) == pytest.approx(5.3)
    assert d.heat_s == pytest.approx(5.0)
    # a wire that needs more than the edge still stops, and the edge was tried
    d, results = ladder(wire(full_s=6.5), 5.42)
    assert d.kind == "budget"
    assert max(r.heat_s for r in results) == pytest.approx(5.3)


@pytest.mark.parametrize("seed", range(30))
def test_never_a_pulse_at_or_beyond_the_budget(seed):
    rng = np.random.default_rng(seed)
    budget = float(rng.uniform(1.2, 15.0))
    full = float(rng.uniform(1.0, 14.0))
    d, results = ladder(wire(full_s=full, onset_s=min(0.5, full / 2)), budget)
    assert all(r.heat_s < budget for r in results), (budget, [r.heat_s for r in results])
    assert d.kind in ("done", "budget", "failed")
    if d.kind == "done":
        assert d.heat_s < budget


def test_a_saturated_stroke_without_a_major_loop_fails_with_the_reasons():
    def pulse(h):
        return PulseResult(h, 0.8 * min(1.0, h / 2.0), False, "overheated")

    d, _ = ladder(pulse, 4.0)
    assert d.kind == "failed"
    assert "overheated" in d.why


def test_candidate_takes_the_shortest_major_within_2_percent():
    res = [PulseResult(4.0, 0.744, False, "short"), PulseResult(4.5, 0.87, False, "short"),
           PulseResult(5.0, 0.876, True), PulseResult(6.0, 0.877, True)]
    assert candidate(res, RULES).heat_s == 5.0


def test_the_last_pulse_runs_on_into_the_hold_only_where_the_ladder_is_done_either_way(
        monkeypatch, tmp_path):
    from pathlib import Path

    import smarig.commission.procedure as proc
    from smarig.recipe import load_recipe

    monkeypatch.setattr(proc, "read_run", lambda d: d)
    monkeypatch.setattr(proc, "identify_run", lambda run, wires: [f"phase of {run}"])
    rig = load_recipe(Path(__file__).parents[2] / "configs" / "prfc.yaml")
    c = proc.Commissioner("sim://", rig, ["sma2"], tmp_path, tmp_path / "rig.yaml")
    # sim:// SMA2: 1.5 s (no stroke), 3 s (major), 2.5 s (short of 2 %): the 3.5 s pulse
    # ends the ladder at 3 s unless it grows the stroke by more than 2 %
    res = [PulseResult(1.5, 0.011, False), PulseResult(3.0, 0.729, True),
           PulseResult(2.5, 0.519, False)]
    cont = c._continuation("sma2", res, 3.5, 3.82, {3.0: "run-3.0"})
    assert cont["chosen_s"] == 3.0 and cont["phase"] == "phase of run-3.0"
    lo, hi = cont["stroke_mm"]
    assert lo == 0.0 and hi == pytest.approx(1.02 * 0.729, abs=0.002)
    assert cont["short_mm"][0] > cont["short_mm"][1]  # (no "unless major" range)
    # sim:// SMA1's 4.5 s pulse below its 5 s candidate: a stroke short of 2 % below 5 s's
    # leaves 5 s still growing (a 5.5 s pulse follows), so never done either way; a stroke
    # from 0.876 / 1.02 to 1.02 x 0.876 ends the ladder at 5 s only if identify refuses
    # the 4.5 s pulse (a major 4.5 s pulse would be the heating time)
    res1 = [PulseResult(2.0, 0.016, False), PulseResult(4.0, 0.744, False),
            PulseResult(5.0, 0.876, True)]
    cont1 = c._continuation("sma1", res1, 4.5, 5.85, {5.0: "run-5.0"})
    assert cont1["chosen_s"] == 5.0
    assert cont1["stroke_mm"][0] > cont1["stroke_mm"][1]
    lo, hi = cont1["short_mm"]
    assert lo == pytest.approx(0.876 / 1.02, abs=0.003) and hi == pytest.approx(1.02 * 0.876, abs=0.003)
    # nothing decided yet: no run-on
    assert c._continuation("sma1", res1[:2], 5.0, 5.85, {}) is None
