"""Headline figures of a run, from the ``smarig analyze`` document (the same code:
:func:`smarig.analysis.runs.analyze_run`).

Used at the end of ``smarig run``, by ``smarig analyze``, by ``smarig runs`` (one
figure per run) and by the HTML report's summary. Per mode (docs/cli.md):

- binary, prfc: per wire the mean cycle time, its parts T_ab..T_df (the
  latency on cooling T_cd is what PRFC shortens), the stroke (max displacement)
  and the heating energy, over the cycles analysed;
- prdfc, displacement, tracking: the tracking figures (RMSE, max error, overshoot,
  settling time);
- profile: the maximum displacement and the peak heating voltage (a waveform
  has no binary cycles; ``smarig plot`` draws its loops).

A run too short for its figures gets the reason and the length it needs.
"""

from __future__ import annotations

import logging
import math
from contextlib import contextmanager
from typing import Any

import numpy as np

TRACKING_MODES = ("prdfc", "displacement", "tracking")
CYCLE_MODES = ("binary", "prfc")
# a 0.5 mm wire's cooling stroke ends about 50 s after heating off (T_cd + T_df: the
# simulated SMA1's and the thesis's are in docs/cli.md), and point f needs 5 s of flat
# tail after it
COOL_AFTER_OFF_S = 70.0


@contextmanager
def quiet_analysis(enabled: bool = True):
    """Silence the analysis's per-cycle warnings (tracking runs: many short heating
    periods that are not binary cycles)."""
    lg = logging.getLogger("smarig.analysis")
    old = lg.level
    if enabled:
        lg.setLevel(logging.ERROR)
    try:
        yield
    finally:
        lg.setLevel(old)


def mean_of(rows: list[dict], key: str) -> float | None:
    vals = [r[key] for r in rows if r.get(key) is not None and math.isfinite(r[key])]
    return float(np.mean(vals)) if vals else None


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def wire_means(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """Per wire, the mean of every cycle figure over the analysed cycles (``n`` cycles)."""
    out = []
    wires = list(dict.fromkeys(r["wire"] for r in doc["cycles"]))
    for w in wires:
        rows = [r for r in doc["cycles"] if r["wire"] == w]
        keys = [k for k, v in rows[0].items() if isinstance(v, int | float) and k != "wire"]
        m: dict[str, Any] = {"wire": w, "n": len(rows)}
        m.update({k: mean_of(rows, k) for k in keys})
        out.append(m)
    return out


def needed_duration_s(doc: dict[str, Any], run: Any) -> float | None:
    """Run length a cycle run needs for its figures: the last heating off + 70 s,
    rounded up to 10 s (None when the run has no heating)."""
    offs = [e["t_s"] for e in run.events if e.get("kind") == "heat_off"]
    if not offs:
        return None
    return float(math.ceil((max(offs) + COOL_AFTER_OFF_S) / 10.0) * 10.0)


def headline(doc: dict[str, Any], run: Any = None) -> list[str]:
    """Lines of headline figures for ``doc`` (the analyze document); a run too short
    for them gets why and how long it should be (needs ``run``, the RunData)."""
    mode = doc["mode"]
    if mode in TRACKING_MODES or (doc["tracking"] and not doc["cycles"]):
        tr = doc["tracking"]
        if not tr:
            return ["no tracking figures: the run recorded no displacement reference"]
        return [
            f"tracking: RMSE {_f(tr.get('rmse_mm'), '.3f')} mm, max error "
            f"{_f(tr.get('max_err_mm'), '.3f')} mm, overshoot {_f(tr.get('overshoot_mm'), '.3f')}"
            f" mm, settling {_f(tr.get('settling_s'), '.1f')} s"
        ]
    if mode == "profile":
        if run is None:
            return ["profile run: no binary cycles (smarig plot draws its loops)"]
        disp = run.col("disp_mm")
        volts = [run.wire(w, "volts") for w in run.wires if f"{w}_volts" in run.columns]
        vmax = max((float(np.nanmax(v)) for v in volts if len(v)), default=float("nan"))
        return [
            f"profile: max displacement {np.nanmax(disp):.3f} mm, peak heating voltage "
            f"{vmax:.2f} V (a waveform has no binary cycles: smarig plot draws its loops)"
        ]
    if not doc["cycles"]:
        reasons = "; ".join(sorted({s["reason"] for s in doc["skipped"]})) or "no heating cycle"
        lines = [f"no cycle figures: {reasons}"]
        need = needed_duration_s(doc, run) if run is not None else None
        have = float(run.t[-1]) if run is not None and len(run.t) else None
        if need is not None and have is not None and have < need:
            lines.append(
                f"the run lasted {have:.0f} s: the wire had not finished extending; run at least "
                f"{need:.0f} s (last heating off + {COOL_AFTER_OFF_S:.0f} s: the cooling stroke "
                f"and 5 s of flat tail), e.g. --duration {need:.0f}"
            )
        return lines
    lines = []
    for m in wire_means(doc):
        n = m["n"]
        lines.append(
            f"{m['wire']}: {'cycle' if n == 1 else f'{n} cycles, mean cycle'} "
            f"{_f(m.get('cycle_s'), '.1f')} s (T_ab {_f(m.get('T_ab_s'), '.2f')}, T_bc "
            f"{_f(m.get('T_bc_s'), '.2f')}, T_cd {_f(m.get('T_cd_s'), '.2f')}, T_df "
            f"{_f(m.get('T_df_s'), '.2f')} s), stroke {_f(m.get('max_disp_mm'), '.3f')} mm, "
            f"energy {_f(m.get('energy_j'), '.1f')} J"
        )
    if len(lines) > 1:
        lines.append(f"mean cycle over the wires {_f(mean_of(doc['cycles'], 'cycle_s'), '.1f')} s")
    if doc["skipped"]:
        lines.append(f"({len(doc['skipped'])} cycle(s) not analysed: smarig analyze says why)")
    return lines


def one_figure(doc: dict[str, Any], run: Any = None) -> str:
    """One headline figure for a table row (``smarig runs``)."""
    mode = doc["mode"]
    if mode in TRACKING_MODES:
        r = doc["tracking"].get("rmse_mm")
        return "-" if r is None else f"RMSE {r:.3f} mm"
    if mode == "profile" and run is not None and len(run.t):
        return f"max {np.nanmax(run.col('disp_mm')):.3f} mm"
    c = mean_of(doc["cycles"], "cycle_s")
    return "-" if c is None else f"cycle {c:.1f} s"
