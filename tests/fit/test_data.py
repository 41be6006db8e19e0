"""Loading a run for fitting, and the replay's agreement with the recorded signal path."""

from __future__ import annotations

import numpy as np
import pytest
from fitcases import CH6_PEAKS, CH6_SLOPE, CH6_START_S

from smarig.fit import FitError, load_run, replay
from smarig.fit.data import first_cycle_end_s, from_arrays, window
from smarig.fit.synth import binary_duty, synth_run
from smarig.plant import RigParams, preset, rig_preset


def test_load_run_folds_the_pulse_into_the_duty(binary_run):
    d = load_run(binary_run(5.0))
    assert d.wire == "sma1" and d.ambient_c == 24.0
    assert d.n == 3001 and d.duty_eff.shape == (3000,)
    pulse = 1100e-6 / 0.05
    # off: only the pulse's on-time; full heating: 1.0
    assert d.duty_eff[0] == pytest.approx(pulse, rel=1e-9)
    assert d.duty_eff.max() == pytest.approx(1.0)
    # heating from t = 5 s for 5 s: intervals 100..199 are on (the duty echoed at frame i+1)
    on = np.nonzero(d.duty_eff > 0.5)[0]
    assert on[0] == 100 and on[-1] == 199


def test_noise_levels_are_those_of_the_sensors(binary_run):
    d = load_run(binary_run(5.0))
    # laser noise 1.5 µm plus the 4.9 µm ADC step: between 1 and 3 µm
    assert 0.001 < d.sigma_disp_mm < 0.003
    # resistance from three-count-averaged taps: a few milliohm
    assert 0.001 < d.sigma_r_ohm < 0.008


def test_replay_reproduces_a_noise_free_run(tmp_path):
    wire = preset("sma1")
    path = synth_run(
        tmp_path / "run",
        wire,
        rig_preset("sma1"),
        binary_duty(5.0, 5.0),
        80.0,
        noise=False,
        preset_name="sma1",
    )
    d = load_run(path)
    rp = replay(wire, d)
    step_mm = 5.0 / 1023  # one laser ADC count
    assert np.max(np.abs(rp.disp_mm - d.disp_mm)) <= step_mm
    m = np.isfinite(d.r_ohm)
    assert m.all()
    assert np.max(np.abs(rp.r_ohm - d.r_ohm)) < 0.006  # tap quantisation
    assert d.disp_mm.max() > 0.5


def test_two_heated_wires_are_refused(tmp_path):
    from smarig.record.writer import RunWriter

    w = RunWriter(tmp_path / "run", ["a", "b"])
    for i in range(30):
        row = {c: "" for c in w.columns}
        row.update(
            {
                "t_s": i * 0.05,
                "a_duty": 100,
                "b_duty": 50,
                "disp_mm": 0.0,
                "flags": 2,
                "a_r_raw_ohm": 1.5,
                "b_r_raw_ohm": 1.5,
                "a_r_ohm": 1.5,
                "b_r_ohm": 1.5,
            }
        )
        w.row([row[c] for c in w.columns])
    w.close({"status": "success"})
    with pytest.raises(FitError, match="heated"):
        load_run(tmp_path / "run")
    with pytest.raises(FitError, match="were heated too"):
        load_run(tmp_path / "run", wire="a")


def test_from_arrays_checks_its_input():
    t = np.arange(40) * 0.05
    with pytest.raises(FitError, match="0..255"):
        from_arrays(t, np.full(40, 300.0), np.zeros(40), np.ones(40), ambient_c=24, rig=RigParams())
    with pytest.raises(FitError, match="at least 20"):
        from_arrays(t[:10], np.zeros(10), np.zeros(10), np.ones(10), ambient_c=24, rig=RigParams())


def test_a_run_without_the_pulse(ch6_short_run):
    """configs/profile_ch6.yaml runs with the pulse off: no PULSE flag, so the duty is the
    recorded one alone, no pre-run settle, and a resistance only where the tick fell in the
    PWM on-time (the sim's firmware: probability duty / 255)."""
    d = load_run(ch6_short_run)
    assert d.settle_s == 0.0 and d.settle_duty == 0.0
    assert np.array_equal(d.duty_eff, d.duty_pwm[1:] / 255.0)
    have_r = np.isfinite(d.r_ohm)
    assert not have_r[d.duty_pwm == 0].any()
    # the share of frames with a reading follows the duty (binomial, 38 000 frames: 1 %)
    assert have_r.mean() == pytest.approx(np.mean(d.duty_pwm / 255.0), abs=0.01)
    # ch6's R is 1 ohm in both phases: the readings scatter about it by the tap noise
    assert np.median(d.r_ohm[have_r]) == pytest.approx(1.0, abs=0.01)
    # replaying the truth leaves the sensor noise (ADC step 4.9 µm) once the laser zero,
    # taken on one noisy frame, is removed
    res = replay(preset("ch6"), d).disp_mm - d.disp_mm
    assert np.std(res) < 2.5 * d.sigma_disp_mm and abs(np.mean(res)) < 0.006


def test_first_cycle_and_window(ch6_short_run):
    d = load_run(ch6_short_run)
    end = first_cycle_end_s(d)
    # first triangle: 5 s idle, then 2 * 2.35 / 5.88e-3 = 799.3 s; the duty rounds to 0 for
    # the last 0.5 count (0.0098 V / slope = 1.7 s) and rises again 1.7 s later
    assert end == pytest.approx(CH6_START_S + 2 * CH6_PEAKS[0] / CH6_SLOPE, abs=2.0)
    w = window(d, 0.0, end)
    assert w.n == int(round(end / 0.05)) + 1 and w.duty_eff.shape == (w.n - 1,)


def test_fast_replay_equals_the_rig():
    from smarig.plant import Rig

    wire = preset("sma1")
    rig_p = rig_preset("sma1")
    t = np.arange(1200) * 0.05
    duty = np.where((t >= 5) & (t < 9), 255.0, 0.0)
    d = from_arrays(
        t, duty, np.zeros_like(t), np.ones_like(t), ambient_c=24.0, rig=rig_p, settle_s=0.0
    )
    rp = replay(wire, d, full=True)
    rig = Rig([wire], rig_p, noise=False)
    ref_d, ref_r = [], []
    for i in range(d.n):
        tr = rig.truth()
        ref_d.append(tr.displacement_mm)
        ref_r.append(tr.r_ohm[0])
        if i < d.n - 1:
            rig.step(0.05, [d.duty_eff[i]])
    assert np.max(np.abs(rp.disp_mm - (np.array(ref_d) - ref_d[0]))) < 1e-9
    assert np.max(np.abs(rp.r_ohm - np.array(ref_r))) < 1e-12
    assert rp.temperature_c.max() > 60.0 and rp.xi.max() > 0.3  # it did transform


def test_runs_of_one_settle_settle_once_and_replay_the_same(binary_run, monkeypatch):
    from dataclasses import replace

    from smarig.fit.replay import replay_runs
    from smarig.plant import kernel

    d = load_run(binary_run(5.0))
    assert d.settle_s > 0
    short = window(d, float(d.t_s[0]), float(d.t_s[0]) + 60.0)  # the same settle
    warm = replace(d, ambient_c=d.ambient_c + 2.0)  # another one
    truth = preset("sma1")
    wires = [truth, replace(truth, h0_w_m2k=truth.h0_w_m2k * 1.05), preset("sma1_nodes")]
    settles = []
    real = kernel.settle_wire

    def counted(*a):
        settles.append(1)
        real(*a)

    monkeypatch.setattr(kernel, "settle_wire", counted)
    got = replay_runs(wires, [d, short, warm])
    assert len(settles) == 2 * len(wires)  # d and short share theirs, warm has its own
    for k, run in enumerate([d, short, warm]):
        for i, w in enumerate(wires):
            alone = replay(w, run)  # settles inside replay_wire, as before
            assert np.array_equal(got[k][0][i], alone.disp_mm)
            assert np.array_equal(got[k][1][i], alone.r_ohm)
    assert not np.array_equal(got[0][0][0], got[2][0][0])
