"""The floors PRFC and PRDFC must meet against their baselines, and why a run misses them.

PRFC, per wire, against binary control of that wire alone at the same heating
time and plant settings (the floors of tests/control/test_prfc_sim.py):

- **gain**: ``improvement_pct(binary cycle_s, PRFC cycle_s) >= GAIN_FLOOR_PCT``
  (eq. 4-8), with the PRFC cycle time the mean over the wire's analysed cycles
  less its last one (no heating follows the last cycle, so its analysis window
  runs on past the other wire's final release); a wire with one analysed cycle
  uses that one;
- **latency**: the largest ``T_cd_s`` of the wire's PRFC cycles ``<= LATENCY_MAX_S``.

PRDFC, per run, against the traditional displacement PI with the same
reference and gains at the same plant settings (tests/control/test_prdfc_sim.py):

- **rmse**: ``tracking.rmse_mm <= RMSE_RATIO_MAX x`` the baseline's.

Why a run misses them (``why``, any of):

- ``cut``: the controller cut a wire's heating (a ``cut`` event), an interlock
  tripped, or the run did not end in ``success``;
- ``creep``: a held wire lost more than ``CREEP_MAX_MM`` of its true contraction
  over one hold (simulated rigs only: the plant's ground truth);
- ``overheat``: a held wire's true temperature rose above its Af (a hold sits
  at the edge of martensite start; above Af it only heats the wire);
- ``slow``, ``latency``, ``rmse``: the floor itself was missed with none of the above;
- ``no cycle``: nothing could be analysed (the reasons are in ``detail``);
- ``no baseline``: the run was analysed but its baseline was not (a binary
  baseline the heat budget stopped, say), so there is nothing to compare with.

Inputs are plain documents: ``analyze`` is the ``smarig analyze --json``
document, ``diag`` the per-wire diagnostics a sweep records (``events`` counts
by kind, ``hold_t_max_c``, ``creep_mm``, ``af_c``), so these functions run on
stored sweep records as well as on fresh runs.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from smarig.analysis.compare import improvement_pct

GAIN_FLOOR_PCT = 20.0
LATENCY_MAX_S = 4.0
RMSE_RATIO_MAX = 1.5
CREEP_MAX_MM = 0.05

#: Modes with floors, and the mode of their baseline.
BASELINE_MODE = {"prfc": "binary", "prdfc": "displacement"}


def _causes(status: str, diag: Mapping[str, Any], wire: str | None) -> list[str]:
    out = []
    wires = [wire] if wire is not None else list(diag.get("wires", {}))
    per = diag.get("wires", {})
    cut = status != "success" or diag.get("interlock") or any(
        per.get(w, {}).get("events", {}).get("cut", 0) for w in wires
    )
    if cut:
        out.append("cut")
    if any((per.get(w, {}).get("creep_mm") or 0.0) > CREEP_MAX_MM for w in wires):
        out.append("creep")
    for w in wires:
        d = per.get(w, {})
        t, af = d.get("hold_t_max_c"), d.get("af_c")
        if t is not None and af is not None and t > af:
            out.append("overheat")
            break
    return out


def prfc_floors(
    analyze: Mapping[str, Any],
    baselines: Mapping[str, Mapping[str, Any]],
    diag: Mapping[str, Any],
) -> list[dict[str, Any]]:
    """One row per wire of the PRFC run: figures, ``meets`` (bool) and ``why``.

    Parameters
    ----------
    analyze : dict
        ``smarig analyze --json`` of the PRFC run.
    baselines : dict of wire -> dict
        ``smarig analyze --json`` of each wire's binary baseline run.
    diag : dict
        ``{"interlock": str|None, "wires": {wire: {...}}}`` (module docstring).
    """
    status = str(analyze.get("status", ""))
    wires = list(diag.get("wires", {})) or sorted({c["wire"] for c in analyze.get("cycles", [])})
    rows = []
    for w in wires:
        cyc = [c for c in analyze.get("cycles", []) if c["wire"] == w]
        base = [c for c in baselines.get(w, {}).get("cycles", []) if c["wire"] == w]
        row: dict[str, Any] = {
            "wire": w,
            "n_cycles": len(cyc),
            "binary_cycle_s": float(base[0]["cycle_s"]) if base else None,
            "cycle_s": None,
            "gain_pct": None,
            "t_cd_max_s": None,
        }
        d = diag.get("wires", {}).get(w, {})
        row["hold_t_max_c"] = d.get("hold_t_max_c")
        row["creep_mm"] = d.get("creep_mm")
        causes = _causes(status, diag, w)
        missed = []
        if cyc:
            used = cyc[:-1] if len(cyc) >= 2 else cyc
            row["cycle_s"] = round(float(np.mean([c["cycle_s"] for c in used])), 4)
            row["t_cd_max_s"] = round(max(float(c["T_cd_s"]) for c in cyc), 4)
            if row["binary_cycle_s"] is not None:
                row["gain_pct"] = round(improvement_pct(row["binary_cycle_s"], row["cycle_s"]), 3)
            if row["gain_pct"] is None:
                missed.append("no baseline")
            elif row["gain_pct"] < GAIN_FLOOR_PCT:
                missed.append("slow")
            if row["t_cd_max_s"] > LATENCY_MAX_S:
                missed.append("latency")
        else:
            missed.append("no cycle")
        row["meets"] = not missed and not causes
        row["why"] = ",".join(causes or missed)
        skipped = [s["reason"] for s in analyze.get("skipped", []) if s["wire"] == w]
        if not base:
            skipped.append("the binary baseline has no analysed cycle")
        row["detail"] = "; ".join(skipped)
        rows.append(row)
    return rows


def prdfc_floors(
    analyze: Mapping[str, Any], baseline: Mapping[str, Any], diag: Mapping[str, Any]
) -> list[dict[str, Any]]:
    """One row (``wire`` empty) for a PRDFC run against its displacement-PI baseline."""
    status = str(analyze.get("status", ""))
    tr, btr = analyze.get("tracking") or {}, baseline.get("tracking") or {}
    row: dict[str, Any] = {
        "wire": "",
        "rmse_mm": tr.get("rmse_mm"),
        "baseline_rmse_mm": btr.get("rmse_mm"),
        "rmse_ratio": None,
    }
    causes = _causes(status, diag, None)
    missed = []
    if row["rmse_mm"] is None:
        missed.append("no cycle")
    elif row["baseline_rmse_mm"] is None:
        missed.append("no baseline")
    else:
        row["rmse_ratio"] = round(float(row["rmse_mm"]) / float(row["baseline_rmse_mm"]), 4)
        if row["rmse_ratio"] > RMSE_RATIO_MAX:
            missed.append("rmse")
    per = diag.get("wires", {})
    temps = [d.get("hold_t_max_c") for d in per.values() if d.get("hold_t_max_c") is not None]
    creeps = [d.get("creep_mm") for d in per.values() if d.get("creep_mm") is not None]
    row["hold_t_max_c"] = max(temps) if temps else None
    row["creep_mm"] = max(creeps) if creeps else None
    row["meets"] = not missed and not causes
    row["why"] = ",".join(causes or missed)
    row["detail"] = "" if tr else "no tracking figures"
    return [row]
