"""The balance hold (smarig.control.hold) and the coordinator's balance-hold options, on scripted signals."""

import math

import pytest

from smarig.control import Sample
from smarig.control.hold import BalanceHold, HoldPhase
from smarig.control.pi import PIGains
from smarig.control.prfc import PhaseResistances, PRFCController, PRFCSettings

P = PhaseResistances(r_mf_ohm=1.515, r_as_ohm=1.535, r_af_ohm=1.480, r_ms_ohm=1.470, stroke_mm=0.84)


def _feed(h, r, t0, t1, dt=0.05):
    out = []
    for i in range(int(round((t1 - t0) / dt))):
        out.append(h.update(r, t0 + (i + 1) * dt))
    return out


def test_cold_catch_learns_the_mean_of_its_second_half_and_keeps_it_times_the_factor():
    h = BalanceHold(PIGains(4000.0, 0.0), max_duty=60, learn_s=2.0, keep_factor=1.1,
                    ramp_ohm_s=0.0, balance_fraction=0.5)
    h.start(1.470, 1.470, 0.0, 0.0)
    _feed(h, 1.4725, 0.0, 0.95)  # first half: 10 counts (kp x 2.5 mOhm), not averaged
    _feed(h, 1.4750, 0.95, 1.95)  # second half: 20 counts
    assert h.phase is HoldPhase.CATCH
    last = _feed(h, 1.4750, 1.95, 2.0)[-1]
    assert h.balance == pytest.approx(20.0, rel=0.01)
    assert last == pytest.approx(22.0, rel=0.01)
    assert h.phase is HoldPhase.KEEP
    # Keep: constant, whatever R does (R is a thermometer off the front).
    assert _feed(h, 1.500, 2.0, 5.0) == pytest.approx([22.0] * 60)
    assert h.reference == pytest.approx(1.470)


def test_warm_hold_starts_at_the_balance_and_does_not_compound():
    h = BalanceHold(PIGains(4000.0, 200.0), max_duty=60, learn_s=2.0, keep_factor=1.05,
                    first_duty=20.0)
    for cycle in range(3):
        h.start(1.470, 1.472, 100.0 * cycle, 0.0)
        assert h.phase is HoldPhase.KEEP
        assert _feed(h, 1.480, 100.0 * cycle, 100.0 * cycle + 10)[-1] == pytest.approx(21.0)
    assert h.balance == pytest.approx(20.0)


def test_a_catch_without_a_learned_balance_is_bumpless():
    h = BalanceHold(PIGains(4000.0, 200.0), max_duty=60)
    h.start(1.470, 1.473, 10.0, 37.0)
    assert h.update(1.473, 10.05) == pytest.approx(37.0, abs=0.05)


def test_keep_duty_is_capped():
    h = BalanceHold(PIGains(4000.0, 0.0), max_duty=15, keep_factor=1.5, first_duty=12.0)
    h.start(1.470, 1.470, 0.0, 0.0)
    assert h.update(1.470, 0.05) == pytest.approx(15.0)


def _settings(**kw):
    return PRFCSettings(phase=(P, P), hold_gains=PIGains(4000.0, 200.0), hold_mode="balance",
                        cycles=1, start_s=0.0, final_hold_s=0.0, dwell_s=1000.0, **kw)


def _hold_then(ctrl, t_hold_end, frames):
    """Wire 0 heats (R 1.515 -> 1.535 -> 1.479), settles to its minimum at R_ms and turns up;
    wire 1 stays cold. Returns wire 0's duties from t_hold_end on, over ``frames`` frames."""
    def r0(t):
        if t < 1.0:
            return 1.515 + 0.020 * t
        if t < 3.0:
            return 1.535 - 0.028 * (t - 1.0)
        if t < 8.0:
            return 1.479 - 0.0018 * (t - 3.0)  # settles to 1.470 (R_ms)
        return 1.470 + 0.004 * min(t - 8.0, 1.0)  # turns up by 4 mOhm: the front
    duties, states = [], []
    for i in range(int(t_hold_end / 0.05) + frames):
        t = i * 0.05
        out = ctrl.update(Sample(t, (r0(t), 1.515), (r0(t), 1.515), 0.0, 3.0, (0, 0)))
        if t >= t_hold_end:
            duties.append(out.duties[0])
            states.append(out.states[0])
    return duties, states


def test_dithered_hold_duty_averages_to_the_fractional_balance():
    ctrl = PRFCController(_settings(hold_first_duty=(11.4, 11.4), hold_keep_factor=1.0,
                                    hold_dither=True))
    duties, states = _hold_then(ctrl, 12.0, 200)
    assert set(states) == {"holding"}
    assert set(duties) == {11, 12}
    assert sum(duties) / len(duties) == pytest.approx(11.4, abs=0.01)


def test_without_dither_the_hold_duty_is_rounded():
    ctrl = PRFCController(_settings(hold_first_duty=(11.4, 11.4), hold_keep_factor=1.0))
    duties, _ = _hold_then(ctrl, 12.0, 100)
    assert set(duties) == {11}


def test_unknown_hold_mode_is_refused():
    with pytest.raises(ValueError, match="hold_mode"):
        PRFCController(PRFCSettings(phase=(P, P), hold_gains=PIGains(4000.0), hold_mode="nope"))


def test_balance_mode_uses_the_balance_hold_and_catch_mode_does_not():
    assert isinstance(PRFCController(_settings()).wire(0).hold, BalanceHold)
    s = PRFCSettings(phase=(P, P), hold_gains=PIGains(4000.0))
    assert not isinstance(PRFCController(s).wire(0).hold, BalanceHold)
    assert math.isnan(PRFCController(_settings()).wire(0).hold.balance)


def test_early_hold_starts_above_the_front_of_a_wire_whose_front_starts_at_r_ms():
    ctrl = PRFCController(_settings(hold_first_duty=(20.0, 20.0), hold_early_ohm=0.002))
    _hold_then(ctrl, 12.0, 20)  # first hold: at the turn-up (no minimum known yet)
    hold_events = [e for e in ctrl.events() if e["kind"] == "hold"]
    assert len(hold_events) == 1 and "turned up" in hold_events[0]["detail"]
    w = ctrl.wire(0)
    assert abs(w.last_min - P.r_ms_ohm) <= 0.002  # within hysteresis_ohm: early allowed
    # Second settling of the same wire: R falls from R_af towards R_ms.
    ctrl.release(0, 99.0, "test")
    ctrl.settle(0, 100.0)
    t, started = 100.0, None
    while started is None and t < 110.0:
        t += 0.05
        r = 1.479 - 0.0018 * (t - 100.0)
        ctrl.update(Sample(t, (r, 1.515), (r, 1.515), 0.0, 3.0, (0, 0)))
        if w.state.value == "holding":
            started = r
    assert started is not None
    assert P.r_ms_ohm < started < P.r_ms_ohm + 0.002  # the smoothed R (1 s) lags the falling R
    assert t < 105.0  # before R reached its minimum (at 105 s): above the front
    assert "before the front" in ctrl.events()[-1]["detail"]


@pytest.mark.parametrize("smoothed, ends_at_the_spike", [(False, True), (True, False)])
def test_one_noisy_frame_below_r_af_ends_the_heating_only_unsmoothed(smoothed, ends_at_the_spike):
    ctrl = PRFCController(_settings(smoothed_end=smoothed))

    def r0(t):
        if t < 1.0:
            return 1.515 + 0.020 * t  # martensite rise to R_as
        r = 1.535 - 0.020 * (t - 1.0)  # contraction: 1.481 at 3.7 s, R_af 1.480 at 3.75 s
        return r - 0.006 if abs(t - 3.5) < 0.01 else r  # one frame 6 mOhm low: 1.479 < R_af
    off = None
    for i in range(120):
        t = i * 0.05
        ctrl.update(Sample(t, (r0(t), 1.515), (r0(t), 1.515), 0.0, 3.0, (0, 0)))
        if off is None and any(e["kind"] == "heat_off" for e in ctrl.events()):
            off = t
    assert off is not None
    assert (abs(off - 3.5) < 0.01) is ends_at_the_spike
    if smoothed:
        assert 3.75 <= off <= 4.2  # R_af reached, plus the 0.25 s smoothing
