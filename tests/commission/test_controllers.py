"""The commissioning controllers on scripted samples (pure, no rig)."""

from __future__ import annotations

import math

import pytest

from smarig.commission.controllers import CoolToFlatTail, HoldScan, TailRules
from smarig.control import BinaryController, BinaryPlan, Sample


def _sample(t, disp, r=1.5, n=2):
    return Sample(t, (r,) * n, (r,) * n, disp, 3.0, (0,) * n)


def test_a_pulse_run_ends_once_the_tail_is_flat_and_back_down():
    inner = BinaryController((BinaryPlan(heat_start_s=5.0, heat_s=2.0), None))
    c = CoolToFlatTail(inner, 0, 7.0, TailRules(min_cool_s=5, flat_s=5, flat_mm=0.01))
    done_at = None
    for i in range(0, 2400):
        t = i * 0.05
        # rises 0.8 mm while heating, then falls back exponentially (tau 8 s)
        d = 0.0 if t < 5 else (0.8 * min(1.0, (t - 5) / 2) if t < 7 else 0.8 * math.exp(-(t - 7) / 8))
        out = c.update(_sample(t, d))
        if 5 <= t < 7:
            assert out.duties[0] == 255 and out.duties[1] == 0
        if out.done:
            done_at = t
            break
    assert done_at is not None
    # back below 5 % of the peak (t > 7 + 8 ln 20 = 31 s) and flat within 0.01 mm over 5 s
    assert done_at > 7 + 8 * math.log(20)
    assert out.duties == (0, 0) and out.state == "cooled"
    assert [e["kind"] for e in c.events()] == ["heat_on", "heat_off", "cooled"]


def test_a_wire_that_never_cools_ends_at_max_cool_s():
    inner = BinaryController((BinaryPlan(heat_start_s=1.0, heat_s=1.0),))
    c = CoolToFlatTail(inner, 0, 2.0, TailRules(max_cool_s=20))
    for i in range(2000):
        t = i * 0.05
        out = c.update(Sample(t, (1.5,), (1.5,), 0.5 + 0.01 * t, 3.0, (0,)))
        if out.done:
            break
    assert out.state == "cool_timeout" and t == pytest.approx(22.0, abs=0.06)


def _scan(steps, catch=30.0):
    h = HoldScan(1, 0, r_as=1.53, r_af=1.47, r_ms=1.46, heat_s=5.0)
    h.catch_duty = catch
    h.steps = steps
    return h


def test_the_scan_repeats_the_first_creeping_duty_then_reads_the_line_off_two_steps():
    h = _scan([], catch=25.0)
    h.duty = 25.0
    slopes = iter([-0.5, 0.1, 0.2, -2.0, -3.0, -5.0])  # first step: the catch's settling
    h._slope_um_s = lambda t: next(slopes)
    duties = []
    for k in range(6):
        duties.append(h.duty)
        h._next_step(8.0 * (k + 1))
        if h.state == "cooling":
            break
    d1 = 25.0 * 0.88**3
    assert duties == pytest.approx([25.0, 22.0, 19.36, d1, d1, d1 * 0.88])
    # speeds 3 um/s at d1 and 5 um/s at 0.88 d1: zero speed at d1 + 3 / k
    k = 2.0 / (d1 - 0.88 * d1)
    assert h.held_duty == pytest.approx(d1 + 3.0 / k)
    assert h.result == "scanned"


def test_the_hold_duty_is_clamped_to_the_catchs_balance():
    h = _scan([], catch=20.0)
    h._finish(40.0, [(17.4, 3.0), (15.3, 3.1)])  # nearly flat speeds: the line runs far up
    assert h.held_duty == pytest.approx(20.0)


def _checked(balance, rules, creep_k=math.nan, cool_after=True, fall=None, steps=20000):
    """Run a HoldScan from the end of its scan (estimate 20 counts) through its check on a
    scripted wire that creeps at 2 um/s per count its keep duty lies below ``balance``
    (``creep_k``: the creep speed line the scan would have read, um/s per count), or whose
    displacement falls by ``fall(keep, since)`` mm a 50 ms sample in its holds."""
    from smarig.commission.controllers import CheckRules

    if fall is None:
        def fall(keep, since):
            return 0.05 * 2e-3 * max(0.0, balance - keep)

    h = HoldScan(1, 0, r_as=1.53, r_af=1.47, r_ms=1.46, heat_s=5.0,
                 check=CheckRules(**rules), cool_after=cool_after)
    h.scan_duty = 20.0
    h.creep_k = creep_k
    h.tail.base = 0.5  # the displacement before the scan's first heating
    h._reheat(0.0, 20.0)
    disp, sent, t, out = 0.5, [], 0.0, None
    for i in range(1, steps):
        t = i * 0.05
        since = t - h.since
        if h.state == "heating":
            r = 1.52 if since < 1.0 else 1.46
        elif h.state == "settling":
            r = 1.455 if since < 2.0 else 1.465
        else:
            r = 1.51 if h.state == "recool" else 1.46
        if h.state == "check":
            keep = rules.get("keep_factor", 1.02) * h._try_duty
            disp -= fall(keep, since)
            sent.append((h._try_duty, out.duties[0] if out else 0))
        out = h.update(Sample(t, (r,), (r,), disp, 3.0, (0,)))
        if out.done:
            break
    return h, out, sent


def test_the_check_raises_the_duty_until_a_60_s_hold_stays_within_the_drift_limit():
    h, out, sent = _checked(22.3, {"max_tries": 4})
    # 20 -> 21 -> 22.05 counts: keep 1.02 x 22.05 = 22.49 is above the scripted balance
    assert [round(d, 2) for d, _, _, _ in h.tries] == [20.0, 21.0, 22.05]
    assert [ok for *_, ok in h.tries] == [False, False, True]
    assert h.tries[0][2] < 10 and h.tries[1][2] < 20  # a drifting try stops at once
    assert h.tries[2][2] == pytest.approx(60.0, abs=0.1) and h.tries[2][1] <= 0.015
    assert h.held_duty == pytest.approx(22.05) and h.scan_duty == 20.0
    assert out.state == "scanned" and out.duties == (0,)
    # the hold sends 1.02 x the try's duty, dithered between counts to that mean
    last = [s for d, s in sent if d == h.held_duty]
    assert sum(last) / len(last) == pytest.approx(1.02 * 22.05, abs=0.05)
    kinds = [e["kind"] for e in h.events()]
    assert kinds.count("hold_check") == 3 and kinds.count("heat_on") == 3
    assert "hold duty 22.05 counts (scan 20.00" in [e for e in h.events()
                                                   if e["kind"] == "release"][0]["detail"]


def test_the_check_gives_up_after_its_tries_and_says_so():
    h, out, _ = _checked(40.0, {"max_tries": 2})
    assert len(h.tries) == 2 and not any(ok for *_, ok in h.tries)
    assert out.state == "failed" and math.isnan(h.held_duty)
    why = [e for e in h.events() if e["kind"] == "release"][0]["detail"]
    assert why.startswith("no hold duty held the wire within 0.015 mm over 60 s in 2 tries")


def _ladder_pulse(stroke_mm, limit_s=200.0, **ranges):
    """A HoldScan run as a 2 s ladder pulse that may go on into the scan when its stroke
    lies within 0.5 .. 0.9 mm (or ``ranges``); a scripted wire that contracts by
    ``stroke_mm`` while heated (its resistance still falling fast at heating off: too short
    a pulse for identify), turns 2 s after heating off and then cools back."""
    h = HoldScan(1, 0, r_as=1.53, r_af=1.47, r_ms=1.46, heat_s=5.0, pulse_s=2.0,
                 **(ranges or {"continue_stroke_mm": (0.5, 0.9)}),
                 tail=TailRules(min_cool_s=5, flat_s=5, flat_mm=0.01))
    heated, out, t = [], None, 0.0
    for i in range(int(limit_s / 0.05)):
        t = i * 0.05
        if t < 5.0:
            r, d = 1.50, 0.0
        elif t < 7.0:
            r, d = 1.52 - 0.03 * (t - 5.0), stroke_mm * (t - 5.0) / 2.0
        elif t < 9.0:
            r, d = 1.455, stroke_mm
        else:
            r, d = 1.465, stroke_mm * math.exp(-(t - 9.0) / 4.0)
        out = h.update(Sample(t, (r,), (r,), d, 3.0, (0,)))
        if out.duties[0] > 0:
            heated.append(t)
        if out.done or h.state == "catch":
            break
    return h, out, heated


def test_a_ladder_pulse_whose_stroke_says_go_on_stays_a_plain_pulse():
    h, out, heated = _ladder_pulse(0.3)
    # exactly the 2 s binary pulse at full voltage (no R_af end), then its flat tail
    assert min(heated) == pytest.approx(5.0) and max(heated) == pytest.approx(6.95)
    assert out.done and out.state == "cooled"
    # no hold and no release: identify reads the record as a binary pulse
    assert [e["kind"] for e in h.events()] == ["heat_on", "heat_off", "cooled"]


def test_a_ladder_pulse_that_ends_the_ladder_runs_on_into_the_scan_at_its_turn():
    h, out, heated = _ladder_pulse(0.7)
    assert max(heated) == pytest.approx(6.95)
    kinds = [e["kind"] for e in h.events()]
    assert kinds == ["heat_on", "heat_off", "continue", "hold"]
    assert h.state == "catch" and not out.done
    ev = next(e for e in h.events() if e["kind"] == "continue")
    assert 9.0 <= ev["t_s"] < 11.0 and "stroke 0.7000 mm" in ev["detail"]


def test_a_ladder_pulse_identify_refuses_runs_on_where_only_a_major_loop_would_go_on():
    # within continue_if_short_mm the run goes on only if identify's heating test refuses
    # the pulse: here its resistance still falls at heating off (too short a pulse)
    h, out, _ = _ladder_pulse(0.7, continue_if_short_mm=(0.6, 0.8))
    ev = next(e for e in h.events() if e["kind"] == "continue")
    assert "identify refuses it: not a major loop: too short a pulse (2.00 s)" in ev["detail"]
    assert h.state == "catch"
    # outside that range it stays a plain pulse
    h, out, _ = _ladder_pulse(0.5, continue_if_short_mm=(0.6, 0.8))
    assert out.state == "cooled" and "continue" not in [e["kind"] for e in h.events()]


def test_the_check_with_recool_cools_to_the_tail_before_each_try_and_finds_the_same_duty():
    h, out, _ = _checked(22.3, {"max_tries": 4, "recool": True})
    assert [round(d, 2) for d, _, _, _ in h.tries] == [20.0, 21.0, 22.05]
    assert h.held_duty == pytest.approx(22.05) and out.state == "scanned"
    details = [e["detail"] for e in h.events() if e["kind"] == "heat_on"]
    assert details and not any("re-heated" in d for d in details)


def test_a_try_heading_past_twice_the_limit_ends_early():
    # the first try (keep 1.02 x 20 = 20.4 counts, 0.6 below the scripted balance of 21)
    # creeps 1.2 um/s: it would pass a 0.05 mm limit only after 42 s, but by 10 s it is
    # heading for 0.012 + 0.0012 x 50 = 0.072 mm by 60 s, over 1.2 x 0.05 mm
    h, _, _ = _checked(21.0, {"max_tries": 1, "max_drift_mm": 0.05, "early_factor": 1.2})
    (duty, drift, held_s, ok), = h.tries
    assert not ok and held_s == pytest.approx(10.0, abs=0.1) and drift < 0.05
    why = [e["detail"] for e in h.events() if e["kind"] == "hold_check"][0]
    assert "creeping 1.20 um/s over the last 10 s: 0.071 mm by 60 s" in why
    # without the early end the same try runs until its drift passes the limit
    h, _, _ = _checked(21.0, {"max_tries": 1, "max_drift_mm": 0.05, "early_factor": 0.0})
    assert h.tries[0][2] == pytest.approx(0.05 / 1.2e-3, abs=2.0)


def test_rungs_up_follows_the_shortfall_on_the_scans_line_within_its_cap():
    from smarig.commission.controllers import rungs_up

    # 1.5 um/s at 1.0 um/s per count: 1.5 counts short of 20, 7.5 %: two 5 % rungs
    assert rungs_up(20.0, 1.5, 1.0, 0.05, 2) == 2
    assert rungs_up(20.0, 0.5, 1.0, 0.05, 2) == 1  # 2.5 %: the next rung
    assert rungs_up(20.0, 10.0, 1.0, 0.05, 2) == 3  # 50 %: capped at 1 + skip_rungs
    assert rungs_up(20.0, 10.0, 1.0, 0.05, 0) == 1  # skip_rungs 0: one rung at a time
    # no line from the scan, or a try that did not creep: one rung
    assert rungs_up(20.0, 1.5, math.nan, 0.05, 2) == 1
    assert rungs_up(20.0, 1.5, -1.0, 0.05, 2) == 1
    assert rungs_up(20.0, 0.0, 1.0, 0.05, 2) == 1


def test_a_try_far_short_skips_the_rungs_the_scans_line_says_would_drift():
    # the scripted wire creeps 2 um/s per count of keep (1.02 x the try's duty) below 22.3:
    # the first try (keep 20.4) creeps about 3.8 um/s, 1.9 counts short; the scan's line
    # (2.04 um/s per count of duty) says so, and the next try is two rungs up, 22.05,
    # which holds: the same duty as one rung at a time, one try fewer
    h, out, _ = _checked(22.3, {"max_tries": 4}, creep_k=2.04)
    assert [round(d, 2) for d, _, _, _ in h.tries] == [20.0, 22.05]
    assert [ok for *_, ok in h.tries] == [False, True]
    assert h.held_duty == pytest.approx(22.05) and out.state == "scanned"
    why = [e["detail"] for e in h.events() if e["kind"] == "hold_check"][0]
    assert "counts short: next try 2 rungs up" in why
    # without the skip (or without the scan's line) it climbs one rung at a time
    for rules, k in (({"max_tries": 4, "skip_rungs": 0}, 2.04), ({"max_tries": 4}, math.nan)):
        h, _, _ = _checked(22.3, rules, creep_k=k)
        assert [round(d, 2) for d, _, _, _ in h.tries] == [20.0, 21.0, 22.05]


def test_skipped_rungs_count_towards_the_top_rung_of_max_tries():
    # far short every time: the tries may not pass the top rung, 20 x 1.05 ** (max_tries - 1)
    h, out, _ = _checked(40.0, {"max_tries": 3}, creep_k=2.04)
    assert [round(d, 2) for d, _, _, _ in h.tries] == [20.0, 22.05]
    assert out.state == "failed" and math.isnan(h.held_duty)


def test_the_last_run_ends_at_its_release_without_cooling():
    h, out, _ = _checked(22.3, {"max_tries": 4}, cool_after=False)
    assert out.done and out.state == "scanned" and out.duties == (0,)
    release = [e["t_s"] for e in h.events() if e["kind"] == "release"][0]
    assert h.since == pytest.approx(release)  # ended the sample after its release
    assert "cooled" not in [e["kind"] for e in h.events()]
    h, out, _ = _checked(22.3, {"max_tries": 4})
    assert "cooled" in [e["kind"] for e in h.events()]


def _pulse_after(drift_until_s, max_cool_s=150.0):
    """A 2 s pulse planned at 5 s on a rig whose displacement still falls 20 um/s (a wire
    returning from an earlier run) until ``drift_until_s``, then rests."""
    def plan(start_s):  # as the pulse mode builds it (modes.build_pulse)
        return BinaryController((BinaryPlan(heat_start_s=start_s, heat_s=2.0), None))

    c = CoolToFlatTail(plan(5.0), 0, 7.0, TailRules(max_cool_s=max_cool_s), replan=plan,
                       heat_start_s=5.0)
    heated, out, n = [], None, 2
    for i in range(int(400 / 0.05)):
        t = i * 0.05
        d = 0.5 - 0.02 * min(t, drift_until_s)
        if heated:
            d += 0.3 if t < heated[0] + 10 else 0.0
        out = c.update(Sample(t, (1.5,) * n, (1.5,) * n, d, 3.0, (0,) * n))
        if out.duties[0] > 0:
            heated.append(t)
        if out.done:
            break
    return c, out, heated


def test_a_pulse_waits_for_the_rig_to_rest_before_heating():
    c, out, heated = _pulse_after(0.0)  # at rest: heats at its planned 5 s
    assert heated[0] == pytest.approx(5.0) and len(heated) == 40
    c, out, heated = _pulse_after(12.0)
    # the drift over the last 3 s is within 0.01 mm only once the rig has rested ~2.5 s
    assert 14.0 <= heated[0] <= 15.5 and len(heated) == 40  # the same 2 s pulse
    assert out.state == "cooled"
    kinds = [e["kind"] for e in c.events()]
    assert kinds[:2] == ["heat_on", "heat_off"]
    assert [e["t_s"] for e in c.events() if e["kind"] == "heat_on"][0] == pytest.approx(heated[0])


def test_a_rig_that_never_rests_is_not_heated():
    c, out, heated = _pulse_after(1e9, max_cool_s=20.0)
    assert not heated and out.done and out.state == "not_idle"
    (ev,) = [e for e in c.events() if e["kind"] == "not_idle"]
    assert ev["t_s"] == pytest.approx(25.0, abs=0.06) and "drifted 0.06" in ev["detail"]


def test_the_hold_scan_waits_for_the_rig_to_rest_before_heating():
    h = HoldScan(1, 0, r_as=1.53, r_af=1.47, r_ms=1.46, heat_s=5.0)
    on = None
    for i in range(600):
        t = i * 0.05
        out = h.update(_sample(t, 0.5 - 0.02 * min(t, 12.0), n=1))
        if out.duties[0] > 0:
            on = t
            break
    assert on is not None and 14.0 <= on <= 15.5


def _checked_warm(rules):
    """A HoldScan's check on a scripted wire that holds at every duty but warms after each
    re-heat: its displacement settles down by 1 um/s per 20.4 counts of keep duty at first,
    decaying over 15 s (the wire's thermal time constant), so a hotter hold lengthens
    more: 0.015 mm over a 60 s hold at the first try's duty."""
    h, out, _ = _checked(0.0, rules, steps=40000,
                         fall=lambda keep, since: 0.05 * 1e-3 * keep / 20.4
                         * math.exp(-since / 15.0))
    return h, out


def test_a_drift_that_more_duty_does_not_slow_is_the_wire_warming_and_gets_a_full_hold():
    rules = {"max_tries": 5, "max_drift_mm": 0.02, "early_factor": 1.2}
    h, out = _checked_warm(rules)
    # tries 1 and 2 end early (their settling extrapolates past the limit); the second,
    # at more duty, crept no slower: the first try's duty is held the whole 60 s, and holds
    duties = [round(d, 2) for d, _, _, _ in h.tries]
    assert duties == [20.0, 21.0, 20.0], h.tries
    assert [ok for *_, ok in h.tries] == [False, False, True]
    assert h.tries[2][2] == pytest.approx(60.0, abs=0.1) and h.tries[2][1] <= 0.02
    assert out.state == "scanned" and h.held_duty == pytest.approx(20.0)
    why = [e["detail"] for e in h.events() if e["kind"] == "hold_check"]
    assert "the drift is the wire warming, not its front" in why[2], why
    # without the rule the check climbs until its tries run out, every one ending early
    h, out = _checked_warm({**rules, "warm_full_hold": False})
    assert len(h.tries) == 5 and not any(ok for *_, ok in h.tries)
    assert out.state == "failed"


def test_a_warming_wire_whose_full_hold_drifts_too_fails_the_check():
    # the same wire with a 0.01 mm limit: the full 60 s hold drifts 0.015 mm
    h, out = _checked_warm({"max_tries": 5, "max_drift_mm": 0.01, "early_factor": 1.2})
    assert [ok for *_, ok in h.tries][-1] is False and out.state == "failed"
    why = [e["detail"] for e in h.events() if e["kind"] == "release"][0]
    assert "more duty only warmed it" in why
