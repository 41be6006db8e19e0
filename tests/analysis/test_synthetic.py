"""analyze on synthetic run directories whose segment boundaries are known exactly."""

from __future__ import annotations

import numpy as np
import pytest
from simruns import write_run

from smarig.analysis.runs import analyze_run, find_cycles
from smarig.record import read_run

DT = 0.05
ON, B, OFF, DROP, F = 5.0, 6.8, 10.0, 22.0, 23.4  # a, b, c, start of the fall, f (s)
PEAK, DIP, OFFSET = 0.84, -0.06, 0.02  # mm
R_WIRE, R_SHUNT, I_ON = 1.5, 1.1, 2.0  # ohm, ohm, A: 6 W with the MOSFET on


def cycle_trace(t: np.ndarray, on: float) -> np.ndarray:
    """Piecewise linear binary cycle: dip to b, steep rise, hold, fall through 90 % to the tail at f."""
    s = t - on
    b, drop, f = B - ON, DROP - ON, F - ON
    rise_end = b + 1.0
    y = np.interp(s, [0.0, b, rise_end, drop, f], [0.0, DIP, PEAK, PEAK, OFFSET])
    return np.where(s < 0, 0.0, y)


def taps(n: int, nw: int) -> np.ndarray:
    v3 = I_ON * 0.08
    v2 = v3 + I_ON * R_SHUNT
    v1 = v2 + I_ON * R_WIRE
    return np.broadcast_to(np.array([v1, v2, v3]), (n, nw, 3)).copy()


def duty_of(t: np.ndarray, on: float, off: float) -> np.ndarray:
    return np.where((t >= on - 1e-9) & (t < off - 1e-9), 255, 0)


@pytest.fixture(scope="module")
def t() -> np.ndarray:
    return np.round(np.arange(0.0, 45.0 + DT / 2, DT), 6)


@pytest.fixture(scope="module")
def single(tmp_path_factory, t):
    d = write_run(
        tmp_path_factory.mktemp("syn") / "run",
        t,
        ["sma1"],
        taps_v=taps(len(t), 1),
        duty_cmd=duty_of(t, ON, OFF)[:, None],
        disp_mm=cycle_trace(t, ON),
        events=[(ON, "sma1", "heat_on"), (OFF, "sma1", "heat_off")],
    )
    return analyze_run(read_run(d))


def test_points_exact_within_one_sample(single):
    (c,) = single["cycles"]
    assert (
        c["wire"] == "sma1"
        and c["heat_on_s"] == ON
        and c["heat_off_s"] == OFF
        and c["release_s"] == OFF
    )
    ms = DROP + 0.1 * (PEAK - 0.0) / (PEAK - OFFSET) * (
        F - DROP
    )  # 90 % of the maximum on the linear fall
    assert c["b_s"] == pytest.approx(B, abs=DT)
    assert c["ms_s"] == pytest.approx(ms, abs=DT)
    assert c["mf_s"] == pytest.approx(F, abs=DT)
    assert c["T_ab_s"] == pytest.approx(B - ON, abs=DT)
    assert c["T_bc_s"] == pytest.approx(OFF - B, abs=DT)
    assert c["T_cd_s"] == pytest.approx(ms - OFF, abs=DT)
    assert c["T_df_s"] == pytest.approx(F - ms, abs=2 * DT)
    assert c["cycle_s"] == pytest.approx((OFF - ON) + (F - OFF), abs=DT)
    assert c["max_disp_mm"] == pytest.approx(PEAK, abs=1e-3)
    assert c["ms_disp_mm"] == pytest.approx(0.9 * c["max_disp_mm"], abs=1e-4)
    assert c["offset_mm"] == pytest.approx(OFFSET, abs=1e-4)


def test_energy_from_taps(single):
    # 6 W for the 5 s of full duty, nothing else.
    assert single["cycles"][0]["energy_j"] == pytest.approx(I_ON**2 * R_WIRE * (OFF - ON), rel=1e-6)


def test_duty_edges_when_no_events(tmp_path, t, single):
    d = write_run(
        tmp_path / "run",
        t,
        ["sma1"],
        taps_v=taps(len(t), 1),
        duty_cmd=duty_of(t, ON, OFF)[:, None],
        disp_mm=cycle_trace(t, ON),
    )
    run = read_run(d)
    (cyc,) = find_cycles(run)
    assert cyc.source == "duty" and cyc.heat_on_s == pytest.approx(ON, abs=DT)
    assert cyc.heat_off_s == pytest.approx(OFF, abs=DT)
    (c,) = analyze_run(run)["cycles"]
    for k in ("b_s", "ms_s", "mf_s", "max_disp_mm"):
        assert c[k] == pytest.approx(single["cycles"][0][k], abs=DT)


def test_two_wires_one_after_the_other(tmp_path):
    """Wire B's stroke does not leak into wire A's figures and vice versa."""
    t = np.round(np.arange(0.0, 80.0 + DT / 2, DT), 6)
    on2 = 40.0
    disp = cycle_trace(t, ON) + 0.8 * cycle_trace(t, on2)
    duty = np.stack([duty_of(t, ON, OFF), duty_of(t, on2, on2 + OFF - ON)], axis=1)
    d = write_run(
        tmp_path / "run",
        t,
        ["sma1", "sma2"],
        taps_v=taps(len(t), 2),
        duty_cmd=duty,
        disp_mm=disp,
        events=[
            (ON, "sma1", "heat_on"),
            (OFF, "sma1", "heat_off"),
            (on2, "sma2", "heat_on"),
            (on2 + OFF - ON, "sma2", "heat_off"),
        ],
    )
    doc = analyze_run(read_run(d))
    a, b = sorted(doc["cycles"], key=lambda c: c["wire"])
    assert a["wire"] == "sma1" and b["wire"] == "sma2"
    assert a["mf_s"] == pytest.approx(F, abs=DT)
    assert b["b_s"] == pytest.approx(on2 + B - ON, abs=DT)
    assert b["mf_s"] == pytest.approx(on2 + F - ON, abs=DT)
    assert b["max_disp_mm"] == pytest.approx(0.8 * PEAK, abs=2e-3)


def test_held_wire_release(tmp_path, t):
    """A held wire: T_cd counts from the release, and the hold does not count in cycle_s."""
    hold_end = 16.0
    disp = cycle_trace(t, ON)
    d = write_run(
        tmp_path / "run",
        t,
        ["sma1"],
        taps_v=taps(len(t), 1),
        duty_cmd=duty_of(t, ON, OFF)[:, None],
        disp_mm=disp,
        events=[
            (ON, "sma1", "heat_on"),
            (OFF, "sma1", "heat_off"),
            (12.0, "sma1", "hold"),
            (hold_end, "sma1", "release"),
        ],
    )
    (c,) = analyze_run(read_run(d))["cycles"]
    assert c["release_s"] == hold_end
    assert c["T_cd_s"] == pytest.approx(c["ms_s"] - hold_end, abs=1e-3)
    assert c["cycle_s"] == pytest.approx((OFF - ON) + (c["mf_s"] - hold_end), abs=1e-3)


def test_no_cycle_reports_why(tmp_path, t):
    d = write_run(
        tmp_path / "run",
        t,
        ["sma1"],
        taps_v=taps(len(t), 1),
        duty_cmd=duty_of(t, ON, OFF)[:, None],
        disp_mm=np.zeros_like(t),
        events=[(ON, "sma1", "heat_on"), (OFF, "sma1", "heat_off")],
    )
    doc = analyze_run(read_run(d))
    assert doc["cycles"] == []
    assert "no stroke" in doc["skipped"][0]["reason"]


def test_prfc_pattern_uses_each_wires_own_stroke(tmp_path):
    """PRFC timing: A heats and is held while B heats; A is released when B reaches R_af.

    A's maximum is its own stroke (B's contraction during A's hold is left out), T_cd counts
    from the release, B's extension during A's next hold is left out of B's cycle, and A's cycle
    ends at A's next heating.
    """
    t = np.round(np.arange(0.0, 70.0 + DT / 2, DT), 6)
    a_on, a_off, b_on, b_off, a_on2 = 5.0, 10.0, 15.0, 20.0, 50.0
    hold_a, fall_a, f_a = 0.80, (21.0, 22.5), 22.5
    a = np.interp(
        t,
        [0, a_on, 6.8, 7.8, a_off, 12.0, fall_a[0], fall_a[1]],
        [0, 0, DIP, PEAK, PEAK, hold_a, hold_a, OFFSET],
    )
    second_rise = np.interp(t, [a_on2, a_on2 + 1.8, a_on2 + 2.8], [OFFSET, OFFSET + DIP, PEAK])
    a = np.where(t >= a_on2, second_rise, a)
    b_rel, b_fall = a_on2 + 5.0, (56.0, 57.5)  # B is released when A reaches R_af again
    b = np.interp(t, [0, b_on, 16.8, 17.8, b_fall[0], b_fall[1]], [0, 0, DIP, 0.7, 0.7, OFFSET])
    duty = np.stack(
        [
            duty_of(t, a_on, a_off)
            + np.where((t >= 12.0) & (t < b_off), 40, 0)
            + duty_of(t, a_on2, b_rel),
            duty_of(t, b_on, b_off) + np.where((t >= 22.0) & (t < b_rel), 40, 0),
        ],
        axis=1,
    )
    ev = [
        (a_on, "sma1", "heat_on"),
        (a_off, "sma1", "heat_off"),
        (12.0, "sma1", "hold"),
        (b_on, "sma2", "heat_on"),
        (b_off, "sma2", "heat_off"),
        (b_off, "sma1", "release"),
        (22.0, "sma2", "hold"),
        (a_on2, "sma1", "heat_on"),
        (a_on2 + 5.0, "sma1", "heat_off"),
        (b_rel, "sma2", "release"),
    ]
    d = write_run(
        tmp_path / "run",
        t,
        ["sma1", "sma2"],
        taps_v=taps(len(t), 2),
        duty_cmd=duty,
        disp_mm=a + b,
        events=ev,
        mode="prfc",
    )
    doc = analyze_run(read_run(d))
    first = next(c for c in doc["cycles"] if c["wire"] == "sma1" and c["heat_on_s"] == a_on)
    assert first["release_s"] == b_off
    assert first["max_disp_mm"] == pytest.approx(PEAK, abs=2e-3)
    # The settling from the peak to the held level happens during the hold, when the other wire
    # moves too: it is left out, so after the release the trace falls from the peak by the wire's
    # own extension and the offset carries the settling drop (docs/analysis.md).
    drop = PEAK - hold_a
    ms = fall_a[0] + 0.1 * PEAK / (hold_a - OFFSET) * (fall_a[1] - fall_a[0])
    assert first["ms_s"] == pytest.approx(ms, abs=DT)
    assert first["T_cd_s"] == pytest.approx(ms - b_off, abs=DT)
    assert first["offset_mm"] == pytest.approx(OFFSET + drop, abs=2e-3)
    assert first["mf_s"] == pytest.approx(f_a, abs=DT)
    assert first["cycle_s"] == pytest.approx((a_off - a_on) + (f_a - b_off), abs=DT)
    (second,) = [c for c in doc["cycles"] if c["wire"] == "sma2"]
    assert second["release_s"] == b_rel
    assert second["max_disp_mm"] == pytest.approx(
        0.7, abs=2e-3
    )  # A's extension in B's hold left out
    assert second["mf_s"] == pytest.approx(b_fall[1], abs=DT)
    assert second["offset_mm"] == pytest.approx(OFFSET, abs=2e-3)
    # energy: 5 s at full duty plus the hold at 40/255 from 12 s to the release
    assert first["energy_j"] == pytest.approx(
        6.0 * (5.0 + 40 / 255 * (b_off - 12.0)), abs=1e-3
    )  # JSON: 3 decimals


def test_identify_refuses_a_held_wire(tmp_path, t):
    from smarig.analysis.identify import identify_run
    from smarig.errors import AnalysisError

    d = write_run(tmp_path / "run", t, ["sma1"], taps_v=taps(len(t), 1), duty_cmd=duty_of(t, ON, OFF)[:, None],
                  disp_mm=cycle_trace(t, ON), events=[(ON, "sma1", "heat_on"), (OFF, "sma1", "heat_off"),
                                                     (16.0, "sma1", "release")])  # fmt: skip
    with pytest.raises(AnalysisError, match="expected a binary cycle"):
        identify_run(read_run(d))


def test_end_fall_ratio_tells_a_finished_fall_from_one_still_going():
    from smarig.analysis.major_loop import end_fall_ratio

    t = np.arange(0.0, 12.0, 0.05)
    on, off = 5.0, 8.0
    # R rises 20 mOhm over 1 s, then falls 60 mOhm: over 1.5 s (done 0.5 s before heating
    # off) or over 2 s (still falling at the same rate at heating off)
    def trace(fall_s):
        r = np.full_like(t, 1.50)
        up = (t >= on) & (t < on + 1.0)
        r[up] = 1.50 + 0.02 * (t[up] - on)
        down = t >= on + 1.0
        r[down] = 1.52 - 0.06 * np.clip((t[down] - on - 1.0) / fall_s, 0.0, 1.0)
        return r

    assert end_fall_ratio(t, trace(1.5), on, off) == pytest.approx(0.0, abs=1e-9)
    assert end_fall_ratio(t, trace(2.0), on, off) == pytest.approx(1.0, rel=0.05)
    assert np.isnan(end_fall_ratio(t, np.full_like(t, 1.5), on, off))  # no fall at all
