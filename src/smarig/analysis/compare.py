"""Side-by-side figures of several runs and the improvement in cycle time (thesis eq. 4-8).

    improvement = (T_binary - T_new) / T_binary * 100 %                      (eq. 4-8)

with T the mean cycle time. The first ``n_baseline`` runs are the baseline
(e.g. a binary run of SMA1 and one of SMA2), pooled by wire; every other run
is compared with it per wire (mean cycle time of the wire's cycles) and over
all wires (mean of the per-wire means, as the thesis's 54.5 s against 39.8 s).

Runs on a displacement reference (displacement PI, PRDFC, tracking) have no
binary cycles; when every run has tracking figures and the baseline no cycle,
they are compared by their whole-reference tracking error instead: each run's
``rmse_full_mm`` and ``max_err_full_mm`` and the ratio ``rmse_ratio`` of its
RMSE to the baseline's (the first baseline run), e.g. a PI run first, then
PRDFC and tracking runs on the same reference; the overlay is then aligned on
the reference's start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smarig.analysis.runs import analyze_run
from smarig.errors import AnalysisError
from smarig.record import RunData

FIGURES = (
    "T_ab_s",
    "T_bc_s",
    "T_cd_s",
    "T_df_s",
    "cycle_s",
    "max_disp_mm",
    "offset_mm",
    "energy_j",
)


def heating_start_s(run: RunData) -> float:
    """First heating on of any wire (events, else the first non-zero duty), s."""
    ons = [float(e["t_s"]) for e in run.events if e.get("kind") == "heat_on"]
    if ons:
        return min(ons)
    starts = []
    for w in run.wires:
        col = f"{w}_duty_cmd" if f"{w}_duty_cmd" in run.columns else f"{w}_duty"
        if col in run.columns:
            nz = np.nonzero(np.nan_to_num(run.columns[col]) > 0)[0]
            if len(nz):
                starts.append(float(run.t[nz[0]]))
    if not starts:
        raise AnalysisError(f"{run.path}: no heating found (no heat_on event and no non-zero duty)")
    return min(starts)


def wire_means(doc: dict) -> dict[str, dict[str, float | int]]:
    """Mean of each figure over each wire's analysed cycles, plus ``n_cycles``."""
    out: dict[str, dict[str, float | int]] = {}
    wires = sorted({c["wire"] for c in doc["cycles"]})
    for w in wires:
        cyc = [c for c in doc["cycles"] if c["wire"] == w]
        m: dict[str, float | int] = {"n_cycles": len(cyc)}
        for k in FIGURES:
            vals = [c[k] for c in cyc if c.get(k) is not None]
            if vals:
                m[k] = round(float(np.mean(vals)), 4)
        out[w] = m
    return out


def improvement_pct(t_base_s: float, t_new_s: float) -> float:
    """Eq. 4-8: (T_binary - T_new) / T_binary * 100, %."""
    if not t_base_s > 0:
        raise AnalysisError(f"eq. 4-8: expected a positive baseline cycle time, got {t_base_s}")
    return (t_base_s - t_new_s) / t_base_s * 100.0


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare_runs` (``as_dict`` is the ``smarig compare --json`` document)."""

    runs: list[dict]
    baseline: dict[str, dict]
    improvements: list[dict]

    def as_dict(self) -> dict:
        return {"runs": self.runs, "baseline": self.baseline, "improvements": self.improvements}


def compare_runs(runs: list[RunData], n_baseline: int = 1) -> Comparison:
    """Analyse ``runs`` and compare each run after the first ``n_baseline`` with the baseline.

    Raises
    ------
    AnalysisError
        Fewer than two runs, or a baseline without an analysed cycle.
    """
    if len(runs) < 2:
        raise AnalysisError(f"compare: expected at least 2 runs, got {len(runs)}")
    if not 1 <= n_baseline < len(runs):
        raise AnalysisError(f"compare: expected 1 <= baseline runs < {len(runs)}, got {n_baseline}")
    entries = []
    for run in runs:
        doc = analyze_run(run)
        entries.append(
            {
                "run": str(run.path),
                "mode": run.mode,
                "heat_start_s": heating_start_s(run),
                "wires": wire_means(doc),
                "tracking": doc["tracking"],
                "skipped": doc["skipped"],
            }
        )
    baseline: dict[str, dict] = {}
    for e in entries[:n_baseline]:
        for w, m in e["wires"].items():
            baseline.setdefault(w, m)
    tracked = all(e["tracking"].get("rmse_full_mm") is not None for e in entries)
    if tracked and not any("cycle_s" in m for m in baseline.values()):
        base = entries[0]["tracking"]
        for e in entries:  # the plot lines the runs up on their reference, not on heating
            e["heat_start_s"] = e["tracking"]["ref_start_s"]
        items = []
        for e in entries[n_baseline:]:
            tr = e["tracking"]
            items.append({"run": e["run"], "per_wire_pct": {},
                          "baseline_rmse_mm": base["rmse_full_mm"],
                          "rmse_mm": tr["rmse_full_mm"], "max_err_mm": tr["max_err_full_mm"],
                          "rmse_ratio": round(tr["rmse_full_mm"] / base["rmse_full_mm"], 3)
                          if base["rmse_full_mm"] else None})
        return Comparison(entries, baseline, items)
    if not any("cycle_s" in m for m in baseline.values()):
        raise AnalysisError(
            f"compare: the baseline run(s) {', '.join(e['run'] for e in entries[:n_baseline])} "
            "have no analysed cycle"
        )
    improvements = []
    for e in entries[n_baseline:]:
        per_wire = {}
        base_t, new_t = [], []
        for w, m in e["wires"].items():
            b = baseline.get(w)
            if b is None or "cycle_s" not in b or "cycle_s" not in m:
                continue
            per_wire[w] = round(improvement_pct(float(b["cycle_s"]), float(m["cycle_s"])), 2)
            base_t.append(float(b["cycle_s"]))
            new_t.append(float(m["cycle_s"]))
        item: dict = {"run": e["run"], "per_wire_pct": per_wire}
        if base_t:
            tb, tn = float(np.mean(base_t)), float(np.mean(new_t))
            item.update(
                {
                    "baseline_cycle_s": round(tb, 3),
                    "cycle_s": round(tn, 3),
                    "improvement_pct": round(improvement_pct(tb, tn), 2),
                }
            )
        improvements.append(item)
    return Comparison(entries, baseline, improvements)
