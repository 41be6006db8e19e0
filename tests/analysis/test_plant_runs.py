"""analyze and identify on simulated binary runs against the plant's ground truth.

The runs come from the plant directly (:mod:`smarig.plant.experiments`,
sampled like the firmware, with sensor noise) and are written as run
directories; the model's austenite fraction xi and true resistance say when
the transformation really starts and ends. Ground-truth points:

- b: xi first exceeds 1 %;
- d: xi falls below 90 % of its maximum after heating off;
- f: xi comes within 3 % of its maximum of its final value (the flat-tail
  rule's tolerance, applied to the fraction);
- corners: true R at heating on (R_mf), where xi first leaves 0 (R_as), where
  xi first reaches its maximum (R_af) and at the true d (R_ms).

Documented tolerances (docs/analysis.md): b 0.25 s, d 0.5 s, f 10 % of the
true T_df, maximum displacement 0.01 mm, corners 5 milliohm.

The heating time of each wire's major loop is found from the model (until xi
reaches 0.99, plus 0.4 s), so the tests do not depend on the presets'
current calibration.
"""

from __future__ import annotations

import numpy as np
import pytest
from simruns import trace_run

from smarig.analysis.identify import identify_run
from smarig.analysis.runs import analyze_run
from smarig.errors import AnalysisError
from smarig.plant import Rig
from smarig.plant.experiments import binary_cycle
from smarig.record import read_run

PRE_S, POST_S = 5.0, 150.0
WIRES = ("sma1", "sma2")


def major_heat_s(name: str) -> float:
    rig = Rig.from_presets([name], ambient_c=24.0, seed=0, noise=False)
    tr = binary_cycle(rig, 0, 15.0, pre_s=PRE_S, post_s=1.0)
    done = float(tr.t_s[np.argmax(tr.xi[:, 0] >= 0.99)]) - PRE_S
    return round((done + 0.4) / 0.05) * 0.05


def truth_points(tr, heat_off_s: float) -> dict[str, float]:
    t, xi, r = tr.t_s, tr.xi[:, 0], tr.r_ohm[:, 0]
    xmax = float(xi.max())
    i_b = int(np.argmax(xi > 0.01))
    i_as = int(np.argmax(xi > 0.0))
    i_af = int(np.argmax(xi >= xmax - 1e-3))
    i_d = int(np.argmax((t > heat_off_s) & (xi < 0.9 * xmax)))
    tail = float(np.median(xi[t >= t[-1] - 5.0]))
    i_f = int(np.argmax((t > t[i_d]) & (xi <= tail + 0.03 * xmax)))
    disp = tr.true_disp_mm - np.median(tr.true_disp_mm[t < PRE_S])
    return {
        "b_s": t[i_b],
        "ms_s": t[i_d],
        "mf_s": t[i_f],
        "max_disp_mm": float(disp.max()),
        "R_mf_ohm": r[np.searchsorted(t, PRE_S)],
        "R_as_ohm": r[i_as],
        "R_af_ohm": r[i_af],
        "R_ms_ohm": r[i_d],
    }


@pytest.fixture(scope="module", params=WIRES)
def major(request, tmp_path_factory):
    name = request.param
    hs = major_heat_s(name)
    rig = Rig.from_presets([name], ambient_c=24.0, seed=7, noise=True)
    tr = binary_cycle(rig, 0, hs, pre_s=PRE_S, post_s=POST_S)
    d = trace_run(
        tmp_path_factory.mktemp(name) / "run",
        tr,
        [name],
        [(PRE_S, name, "heat_on"), (PRE_S + hs, name, "heat_off")],
    )
    run = read_run(d)
    return name, run, analyze_run(run), truth_points(tr, PRE_S + hs)


def test_cycle_points_match_the_model(major):
    name, run, doc, truth = major
    (c,) = doc["cycles"]
    assert c["b_s"] == pytest.approx(truth["b_s"], abs=0.25)
    assert c["ms_s"] == pytest.approx(truth["ms_s"], abs=0.5)
    t_df = truth["mf_s"] - truth["ms_s"]
    assert c["mf_s"] == pytest.approx(truth["mf_s"], abs=0.1 * t_df)
    assert c["max_disp_mm"] == pytest.approx(truth["max_disp_mm"], abs=0.01)


def test_identify_recovers_the_corner_resistances(major):
    name, run, doc, truth = major
    (p,) = identify_run(run)
    got = p.as_json()
    for key in ("R_mf_ohm", "R_as_ohm", "R_af_ohm", "R_ms_ohm"):
        assert got[key] == pytest.approx(truth[key], abs=0.005), key
    assert got["R_as_ohm"] > got["R_mf_ohm"] > got["R_af_ohm"]  # rise, then fall on contraction
    assert got["stroke_mm"] == pytest.approx(doc["cycles"][0]["max_disp_mm"], abs=1e-3)


@pytest.mark.parametrize("name", WIRES)
def test_identify_refuses_short_and_overheated_pulses(name, tmp_path):
    hs = major_heat_s(name)
    for heat, why in ((0.6 * hs, "too short a pulse"), (hs + 4.0, "overheated")):
        rig = Rig.from_presets([name], ambient_c=24.0, seed=3, noise=True)
        tr = binary_cycle(rig, 0, heat, pre_s=PRE_S, post_s=POST_S)
        d = trace_run(
            tmp_path / f"{heat:.2f}",
            tr,
            [name],
            [(PRE_S, name, "heat_on"), (PRE_S + heat, name, "heat_off")],
        )
        with pytest.raises(AnalysisError, match=why):
            identify_run(read_run(d))


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    """One run heating sma1, then sma2 once sma1 has cooled: the fragment PRFC includes."""
    from smarig.plant.experiments import run_schedule, settle

    rig = Rig.from_presets(list(WIRES), ambient_c=24.0, seed=9, noise=True)
    settle(rig, 90.0)  # as binary_cycle: start from the measurement pulse's steady state
    h1, h2 = major_heat_s("sma1"), major_heat_s("sma2")
    on2 = 110.0

    def duties(t: float) -> list[float]:
        return [
            1.0 if PRE_S - 1e-9 <= t < PRE_S + h1 - 1e-9 else 0.0,
            1.0 if on2 - 1e-9 <= t < on2 + h2 - 1e-9 else 0.0,
        ]

    tr = run_schedule(rig, duties, on2 + h2 + POST_S)
    ev = [(PRE_S, "sma1", "heat_on"), (PRE_S + h1, "sma1", "heat_off"), (on2, "sma2", "heat_on"),
          (on2 + h2, "sma2", "heat_off")]  # fmt: skip
    d = trace_run(tmp_path_factory.mktemp("seq") / "run", tr, list(WIRES), ev)
    return read_run(d), tr, {"sma1": (PRE_S, PRE_S + h1), "sma2": (on2, on2 + h2)}


def test_identify_both_wires_of_one_sequential_run(sequential):
    run, tr, heat = sequential
    got = {p.wire: p.as_json() for p in identify_run(run)}
    assert set(got) == set(WIRES)
    for k, w in enumerate(WIRES):
        t, xi, r = tr.t_s, tr.xi[:, k], tr.r_ohm[:, k]
        on, off = heat[w]
        mine = (t >= on - PRE_S) & (t < (heat["sma2"][0] if w == "sma1" else t[-1] + 1))
        xmax = float(xi[mine].max())
        i_as = int(np.argmax(mine & (xi > 0.0)))
        i_af = int(np.argmax(mine & (xi >= xmax - 1e-3)))
        i_d = int(np.argmax(mine & (t > off) & (xi < 0.9 * xmax)))
        truth = {"R_mf_ohm": r[np.searchsorted(t, on)], "R_as_ohm": r[i_as], "R_af_ohm": r[i_af],
                 "R_ms_ohm": r[i_d]}  # fmt: skip
        for key, value in truth.items():
            assert got[w][key] == pytest.approx(value, abs=0.005), (w, key)


@pytest.mark.parametrize("name", WIRES)
def test_identify_reads_r_ms_within_noise_of_the_truth_on_every_seed(name, tmp_path):
    # R_ms is the holds' set point, so it must not carry one sample's noise: over six
    # noise seeds the local fit reads it within 2 mOhm of the model's R at point d
    # (docs/analysis.md has the measured errors, and the filtered sample's).
    hs = major_heat_s(name)
    errs = []
    for seed in range(1, 7):
        rig = Rig.from_presets([name], ambient_c=24.0, seed=seed, noise=True)
        tr = binary_cycle(rig, 0, hs, pre_s=PRE_S, post_s=POST_S)
        d = trace_run(tmp_path / f"s{seed}", tr, [name],
                      [(PRE_S, name, "heat_on"), (PRE_S + hs, name, "heat_off")])
        (p,) = identify_run(read_run(d))
        errs.append(p.r_ms_ohm - truth_points(tr, PRE_S + hs)["R_ms_ohm"])
    print(name, "R_ms - truth (mOhm):", [round(1e3 * e, 2) for e in errs])
    assert max(abs(e) for e in errs) <= 0.002, errs
