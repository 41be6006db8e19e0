"""Loop plots: resistance-displacement (thesis chapter 4), heating voltage-displacement (chapter 6)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from smarig.analysis.identify import zero_phase_r
from smarig.plots.common import (
    POINT_OFFSET,
    POINT_STYLE,
    at,
    colour,
    cycle_points,
    new_figure,
    save,
)
from smarig.record import RunData

CORNERS = (("r_mf_ohm", "R_mf"), ("r_as_ohm", "R_as"), ("r_af_ohm", "R_af"), ("r_ms_ohm", "R_ms"))
CORNER_COLOURS = ("tab:cyan", "tab:pink", "tab:gray", "black")


def plot_r_disp_loop(
    run: RunData,
    path: str | Path,
    cycles: list[dict],
    phase: dict[str, Any] | None = None,
) -> Path:
    """Resistance against displacement over each wire's first analysed cycle.

    The resistance is the zero-phase filtered raw resistance (as ``identify`` reads it); the four
    phase resistances of ``phase`` (anything with ``r_mf_ohm`` .. ``r_ms_ohm``) are drawn as
    labelled horizontal lines (a string instead is the reason ``identify`` refused the loop:
    one line in the legend) and the points a, b, c, d, f of the cycle are marked on the loop.
    """
    firsts: dict[str, dict] = {}
    for c in cycles:
        firsts.setdefault(c["wire"], c)
    n = max(1, len(firsts))
    fig = new_figure(6.0 * n, 5.0)
    axes = np.atleast_1d(fig.subplots(1, n))
    t = run.t
    disp = run.col("disp_mm")
    for ax, (w, cyc) in zip(axes, firsts.items(), strict=False):
        rf = zero_phase_r(t, run.wire(w, "r_raw_ohm"))
        pre = max(cyc["heat_on_s"] - 3.0, float(t[0]))
        win = (t >= pre) & (t <= cyc["mf_s"] + 2.0)
        ax.plot(disp[win], rf[win], color=colour(run.wires.index(w)), lw=1.2, label=f"{w} loop")
        for name, tp in cycle_points(cyc).items():
            x, y = at(t, disp, tp), at(t, rf, tp)
            ax.plot([x], [y], "o", color=POINT_STYLE[name], ms=7, zorder=5)
            ax.annotate(
                name,
                (x, y),
                textcoords="offset points",
                xytext=POINT_OFFSET[name],
                fontsize=11,
                fontweight="bold",
                color=POINT_STYLE[name],
            )
        pr = (phase or {}).get(w)
        if isinstance(pr, str):
            # the reason identify refused the loop goes into the legend, one short line,
            # never over the data (smarig identify prints it in full)
            ax.plot([], [], " ", label="no phase resistances: not a major loop\n"
                                       "(smarig identify RUN says why)")
        elif pr is not None:
            for (key, label), col in zip(CORNERS, CORNER_COLOURS, strict=True):
                v = getattr(pr, key)
                ax.axhline(v, color=col, lw=0.9, ls="--", label=f"{label} = {v:.4f} ohm")
        ax.set_xlabel("displacement (mm)")
        ax.set_ylabel("resistance (ohm)")
        ax.set_title(f"{w}: resistance-displacement loop")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="center left", fontsize=8, bbox_to_anchor=(0.02, 0.45))
        ax.margins(y=0.08)
    return save(fig, path)


def plot_v_disp_loops(run: RunData, path: str | Path) -> Path:
    """Displacement against heating voltage (chapter 6): major and nested minor loops.

    Each triangle of the profile (from one return to 0 V to the next) gets its own colour.
    """
    t = run.t
    disp = run.col("disp_mm")
    fig = new_figure(6.5 * max(1, len(run.wires)), 5.0)
    axes = np.atleast_1d(fig.subplots(1, max(1, len(run.wires))))
    for ax, w in zip(axes, run.wires, strict=False):
        v = np.nan_to_num(run.wire(w, "volts"), nan=0.0)
        on = v > 1e-9
        starts = np.nonzero(on[1:] & ~on[:-1])[0] + 1
        if on[0]:
            starts = np.concatenate([[0], starts])
        bounds = list(starts) + [len(t)]
        if len(starts) == 0:
            ax.plot(v, disp, lw=1.0)
        for i in range(len(starts)):
            a = bounds[i]
            b = bounds[i + 1]
            peak = float(v[a:b].max())
            ax.plot(
                v[a:b],
                disp[a:b],
                lw=1.1,
                color=f"C{i % 10}",
                label=f"loop {i + 1} (peak {peak:.2f} V)",
            )
        ax.set_xlabel("heating voltage (V)")
        ax.set_ylabel("displacement (mm)")
        ax.set_title(f"{w}: displacement-voltage loops")
        ax.grid(True, alpha=0.3)
        if len(starts):
            ax.legend(loc="lower right", fontsize=8)
    return save(fig, path)
