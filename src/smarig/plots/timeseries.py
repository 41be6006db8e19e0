"""Time plots of a run: heating voltage, resistance (raw and filtered), displacement, force; states strip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import Patch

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

STATE_COLOURS = {
    "heating": "tab:red", "settling": "tab:orange", "holding": "tab:purple", "released": "tab:cyan",
    "cooling": "tab:blue", "martensite": "tab:gray", "wait": "lightgray", "idle": "silver",
    "off": "gainsboro", "done": "black", "cut": "darkred", "profile": "tab:green",
}  # fmt: skip


def plot_time_series(run: RunData, path: str | Path, cycles: list[dict] | None = None) -> Path:
    """Four stacked panels against time: heating voltage (V, eq. 4-7), resistance (ohm),
    displacement (mm, with the reference and the points a, b, c, d, f of ``cycles``), force (N).

    Parameters
    ----------
    run : RunData
    path : path of the PNG to write
    cycles : list of dict, optional
        Analysed cycles (``smarig analyze`` JSON objects) whose points are marked.
    """
    t = run.t
    fig = new_figure(10, 9)
    ax_v, ax_r, ax_d, ax_f = fig.subplots(4, 1, sharex=True, height_ratios=(1, 1.4, 1.6, 0.9))
    for k, w in enumerate(run.wires):
        c = colour(k)
        ax_v.plot(t, run.wire(w, "volts"), color=c, lw=1.2, label=w)
        r_raw = run.wire(w, "r_raw_ohm")
        ax_r.plot(t, r_raw, color=c, lw=0.6, alpha=0.35, label=f"{w} raw")
        ax_r.plot(t, run.wire(w, "r_ohm"), color=c, lw=1.4, label=f"{w} filtered")
        ref_col = f"{w}_r_ref_ohm"
        if ref_col in run.columns and np.any(np.isfinite(run.columns[ref_col])):
            ax_r.plot(t, run.columns[ref_col], color=c, lw=1.0, ls="--", label=f"{w} reference")
    ax_v.set_ylabel("heating voltage (V)")
    ax_v.set_ylim(-0.2, 5.4)
    ax_v.legend(loc="upper right", fontsize=8, ncols=max(1, len(run.wires)))
    ax_r.set_ylabel("resistance (ohm)")
    _robust_ylim(ax_r, [run.wire(w, "r_ohm") for w in run.wires])
    ax_r.legend(loc="upper right", fontsize=8, ncols=max(1, len(run.wires)))

    disp = run.col("disp_mm")
    ax_d.plot(t, disp, color="black", lw=1.2, label="displacement")
    if "ref_mm" in run.columns and np.any(np.isfinite(run.columns["ref_mm"])):
        ax_d.plot(t, run.columns["ref_mm"], color="tab:red", lw=1.0, ls="--", label="reference")
    for cyc in cycles or []:
        pts = cycle_points(cyc)
        for name, tp in pts.items():
            y = at(t, disp, tp)
            ax_d.plot([tp], [y], "o", color=POINT_STYLE[name], ms=6, zorder=5)
            ax_d.annotate(
                name,
                (tp, y),
                textcoords="offset points",
                xytext=POINT_OFFSET[name],
                fontsize=10,
                color=POINT_STYLE[name],
                fontweight="bold",
            )
        ax_d.hlines(
            cyc["ms_disp_mm"] + _baseline(t, disp, cyc["heat_on_s"]),
            cyc["heat_off_s"],
            cyc["mf_s"],
            color="tab:purple",
            lw=0.8,
            ls=":",
        )
    ax_d.set_ylabel("displacement (mm)")
    if cycles:
        ax_d.plot(
            [], [], color="tab:purple", lw=0.8, ls=":", label="90 % of the maximum (rule for d)"
        )
    ax_d.legend(loc="upper right", fontsize=8)
    ax_f.plot(t, run.col("force_n"), color="tab:gray", lw=1.0)
    ax_f.set_ylabel("force (N)")
    ax_f.set_xlabel("time (s)")
    for ax in (ax_v, ax_r, ax_d, ax_f):
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{run.path.name}: {run.mode} run")
    return save(fig, path)


def _baseline(t: np.ndarray, disp: np.ndarray, heat_on_s: float) -> float:
    pre = (t < heat_on_s) & np.isfinite(disp)
    return float(np.median(disp[pre])) if np.any(pre) else 0.0


def _robust_ylim(ax, series: list[np.ndarray]) -> None:
    vals = np.concatenate([s[np.isfinite(s)] for s in series]) if series else np.array([])
    if len(vals) == 0:
        return
    lo, hi = np.percentile(vals, [0.5, 99.5])
    pad = max(0.1 * (hi - lo), 0.005)
    ax.set_ylim(lo - pad, hi + pad)


def _segments(labels: np.ndarray) -> list[tuple[int, int, str]]:
    """Runs of equal labels: (start index, end index exclusive, label)."""
    out: list[tuple[int, int, str]] = []
    if len(labels) == 0:
        return out
    change = np.nonzero(labels[1:] != labels[:-1])[0] + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(labels)]])
    return [(int(a), int(b), str(labels[a])) for a, b in zip(starts, ends, strict=True)]


def plot_states(run: RunData, path: str | Path) -> Path:
    """Controller states as coloured strips against time: one row per wire, one for the controller."""
    t = run.t
    rows = [(w, run.wire(w, "state")) for w in run.wires if f"{w}_state" in run.columns]
    if "state" in run.columns:
        rows.append(("controller", run.columns["state"]))
    names = sorted({str(s) for _, lab in rows for s in lab if str(s)})
    spare = iter(f"C{i}" for i in range(20))
    cmap = {n: STATE_COLOURS.get(n) or next(spare) for n in names}
    fig = new_figure(10, 1.6 + 0.55 * len(rows))
    ax = fig.subplots()
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.05
    for row, (_name, lab) in enumerate(rows):
        segs = [seg for seg in _segments(lab) if seg[2]]
        bars = [(float(t[a]), float(t[b - 1] - t[a] + dt)) for a, b, _s in segs]
        ax.broken_barh(bars, (row - 0.4, 0.8), facecolors=[cmap[s] for _a, _b, s in segs])
    ax.set_yticks(range(len(rows)), [n for n, _ in rows])
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.invert_yaxis()
    ax.set_xlabel("time (s)")
    ax.set_xlim(float(t[0]), float(t[-1]) + dt)
    ax.grid(True, axis="x", alpha=0.3)
    fig.legend(
        handles=[Patch(color=cmap[n], label=n) for n in names],
        loc="outside lower center",
        ncols=min(8, max(1, len(names))),
        fontsize=8,
        frameon=False,
    )
    ax.set_title(f"{run.path.name}: controller states")
    return save(fig, path)
