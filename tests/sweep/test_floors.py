"""The PRFC / PRDFC floors and the failure causes, on synthetic analyze documents."""

from __future__ import annotations

import pytest

from smarig.analysis.floors import CREEP_MAX_MM, prdfc_floors, prfc_floors


def _cyc(wire, cycle_s, t_cd):
    return {"wire": wire, "cycle_s": cycle_s, "T_cd_s": t_cd}


def _diag(**per):
    base = {"events": {"heat_on": 2}, "af_c": 80.0, "hold_t_max_c": 53.0, "creep_mm": 0.01}
    return {"interlock": None, "wires": {w: {**base, **d} for w, d in per.items()}}


BIN = {"sma1": {"cycles": [_cyc("sma1", 54.0, 13.0)]}, "sma2": {"cycles": [_cyc("sma2", 55.0, 14.0)]}}


def test_gain_uses_every_cycle_but_the_last_and_latency_every_cycle():
    doc = {"status": "success", "skipped": [], "cycles": [
        _cyc("sma1", 40.0, 3.0), _cyc("sma1", 42.0, 2.0), _cyc("sma1", 80.0, 3.9),
        _cyc("sma2", 44.0, 2.0), _cyc("sma2", 60.0, 4.5)]}
    rows = {r["wire"]: r for r in prfc_floors(doc, BIN, _diag(sma1={}, sma2={}))}
    assert rows["sma1"]["cycle_s"] == pytest.approx(41.0)
    assert rows["sma1"]["gain_pct"] == pytest.approx(100 * (54 - 41) / 54, abs=1e-3)
    assert rows["sma1"]["t_cd_max_s"] == pytest.approx(3.9)
    assert rows["sma1"]["meets"] and rows["sma1"]["why"] == ""
    # sma2: gain (55 - 44) / 55 = 20 % meets; its last cycle's T_cd 4.5 s does not
    assert rows["sma2"]["gain_pct"] == pytest.approx(20.0)
    assert not rows["sma2"]["meets"] and rows["sma2"]["why"] == "latency"


def test_slow_and_missing_cycles():
    doc = {"status": "success", "cycles": [_cyc("sma1", 50.0, 2.0), _cyc("sma1", 50.0, 2.0)],
           "skipped": [{"wire": "sma2", "heat_on_s": 50.0, "reason": "trace ends early"}]}
    rows = {r["wire"]: r for r in prfc_floors(doc, BIN, _diag(sma1={}, sma2={}))}
    assert rows["sma1"]["why"] == "slow" and not rows["sma1"]["meets"]
    assert rows["sma2"]["why"] == "no cycle" and "trace ends early" in rows["sma2"]["detail"]


def test_a_missing_baseline_is_said_so_not_called_slow():
    doc = {"status": "success", "skipped": [], "cycles": [_cyc("sma1", 40.0, 2.0)] * 2}
    tripped = {"sma1": {"cycles": []}}  # the binary baseline stopped by the heat budget
    row = next(r for r in prfc_floors(doc, tripped, _diag(sma1={})) if r["wire"] == "sma1")
    assert row["gain_pct"] is None and not row["meets"]
    assert row["why"] == "no baseline"
    assert "the binary baseline has no analysed cycle" in row["detail"]
    pd = prdfc_floors({"status": "success", "tracking": {"rmse_mm": 0.03}}, {},
                      _diag(sma1={}, sma2={}))[0]
    assert pd["why"] == "no baseline" and not pd["meets"]


@pytest.mark.parametrize("status, diag, why", [
    ("failed", _diag(sma1={}, sma2={}), "cut"),
    ("success", _diag(sma1={"events": {"cut": 1}}, sma2={}), "cut"),
    ("success", _diag(sma1={"creep_mm": CREEP_MAX_MM + 0.01}, sma2={}), "creep"),
    ("success", _diag(sma1={"hold_t_max_c": 80.5}, sma2={}), "overheat"),
    ("success", _diag(sma1={"creep_mm": 0.2, "hold_t_max_c": 95.0}, sma2={}), "creep,overheat"),
])
def test_causes_fail_a_wire_that_is_fast_enough(status, diag, why):
    doc = {"status": status, "skipped": [], "cycles": [_cyc("sma1", 40.0, 2.0)] * 2}
    row = next(r for r in prfc_floors(doc, BIN, diag) if r["wire"] == "sma1")
    assert row["gain_pct"] > 20 and not row["meets"] and row["why"] == why


def test_prdfc_rmse_bound():
    ok = prdfc_floors({"status": "success", "tracking": {"rmse_mm": 0.03}},
                      {"tracking": {"rmse_mm": 0.025}}, _diag(sma1={}, sma2={}))[0]
    assert ok["rmse_ratio"] == pytest.approx(1.2) and ok["meets"]
    bad = prdfc_floors({"status": "success", "tracking": {"rmse_mm": 0.04}},
                       {"tracking": {"rmse_mm": 0.025}}, _diag(sma1={}, sma2={}))[0]
    assert not bad["meets"] and bad["why"] == "rmse"
    none = prdfc_floors({"status": "failed", "tracking": {}}, {"tracking": {"rmse_mm": 0.02}},
                        _diag(sma1={}, sma2={}))[0]
    assert not none["meets"] and none["why"] == "cut"
