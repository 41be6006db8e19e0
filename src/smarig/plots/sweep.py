"""Plots of a sweep directory: each figure against each swept key, heat maps of two keys.

Reads only the sweep's tables (:mod:`smarig.sweep.store`). Every point of a
wire is one dot; the line is the mean over the other keys and the seeds at
each value (the band one standard deviation). For PRFC the gain over binary
is drawn with its floor; the heat map of the first two numeric keys shows the
mean gain per wire with the floor's contour and, in each cell, how many of its
points meet every floor (PRDFC: the RMSE ratio; other modes: the cycle time).
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from smarig.plots.common import WIRE_COLOURS, new_figure, save
from smarig.sweep.store import SweepDir, read_table

FIGURES = (("cycle_s", "cycle time, s"), ("T_cd_s", "T_cd, s"), ("max_disp_mm", "max. disp., mm"))


def _numeric(vals: list[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals if v is not None)


def _xs(vals: list[Any]) -> tuple[np.ndarray, list[Any]]:
    """Positions on the x axis and the distinct values (numbers as they are, others by rank)."""
    distinct = sorted({v for v in vals if v is not None}, key=lambda v: (str(type(v)), v))
    if _numeric(vals):
        return np.array([np.nan if v is None else float(v) for v in vals]), distinct
    pos = {v: i for i, v in enumerate(distinct)}
    return np.array([pos.get(v, np.nan) for v in vals], dtype=float), distinct


def _against(ax: Any, x: np.ndarray, y: np.ndarray, groups: list[str], distinct: list[Any],
             numeric: bool) -> None:
    for i, g in enumerate(sorted(set(groups))):
        m = np.array([gg == g for gg in groups]) & np.isfinite(y) & np.isfinite(x)
        if not m.any():
            continue
        c = WIRE_COLOURS[i % len(WIRE_COLOURS)]
        ax.plot(x[m], y[m], ".", color=c, alpha=0.35)
        ux = np.unique(x[m])
        mean = np.array([y[m][x[m] == u].mean() for u in ux])
        sd = np.array([y[m][x[m] == u].std() for u in ux])
        ax.plot(ux, mean, "-", color=c, label=g or "run")
        ax.fill_between(ux, mean - sd, mean + sd, color=c, alpha=0.15, linewidth=0)
    if not numeric:
        ax.set_xticks(range(len(distinct)), [str(d) for d in distinct], rotation=30)


def _per_point_wire(tab: dict[str, list[Any]], fig: str) -> dict[tuple[int, str], float]:
    """Mean of ``fig`` over each point's cycles, per wire."""
    acc: dict[tuple[int, str], list[float]] = defaultdict(list)
    for p, w, v in zip(tab["point"], tab["wire"], tab[fig], strict=True):
        if v is not None and w is not None and np.isfinite(v):
            acc[(p, w)].append(float(v))
    return {k: float(np.mean(v)) for k, v in acc.items()}


def write_plots(root: str | Path) -> list[Path]:
    """Write ``plots/<figure>_vs_<key>.png`` and ``plots/map_<a>_<b>.png``; the paths."""
    sd = SweepDir(root)
    meta = sd.meta()
    keys = [k["name"] for k in meta["keys"] if k["name"] != "seed"]
    out_dir = sd.root / "plots"
    out_dir.mkdir(exist_ok=True)
    written: list[Path] = []
    tpath = sd.find_table("table")
    if tpath is None:
        return written
    tab = read_table(tpath, ["point", *keys, "wire", *(f for f, _ in FIGURES)])
    point_vals: dict[int, dict[str, Any]] = {}
    for i, p in enumerate(tab["point"]):
        point_vals.setdefault(p, {k: tab[k][i] for k in keys})
    rpath = sd.find_table("robustness")
    rob = read_table(rpath) if rpath is not None else None
    floor_fig = None
    if rob is not None:
        floor_fig = ("gain_pct", "gain over binary, %", 20.0) if meta["mode"] == "prfc" else (
            "rmse_ratio", "RMSE / baseline RMSE", 1.5)
    varied = [k for k in keys if len({json.dumps(v[k]) for v in point_vals.values()}) > 1]
    for key in varied:
        panels: list[tuple[str, str, dict[tuple[int, str], float], float | None]] = [
            (f, label, _per_point_wire(tab, f), None) for f, label in FIGURES]
        if rob is not None and floor_fig is not None:
            vals = {(p, w): float(v) for p, w, v in zip(rob["point"], rob["wire"],
                                                         rob[floor_fig[0]], strict=True)
                    if v is not None}
            panels.insert(0, (floor_fig[0], floor_fig[1], vals, floor_fig[2]))
        fig = new_figure(4.0 * len(panels), 3.2)
        axes = fig.subplots(1, len(panels), squeeze=False)[0]
        for ax, (_name, label, vals, floor) in zip(axes, panels, strict=True):
            items = sorted(vals.items())
            xv = [point_vals.get(p, {}).get(key) for (p, _), _ in items]
            x, distinct = _xs(xv)
            y = np.array([v for _, v in items], dtype=float)
            _against(ax, x, y, [w for (_, w), _ in items], distinct, _numeric(xv))
            if floor is not None:
                ax.axhline(floor, color="k", linestyle="--", linewidth=1, label="floor")
            ax.set_xlabel(key)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8)
        written.append(save(fig, out_dir / f"figures_vs_{_safe(key)}.png"))
    numeric = [k for k in varied if _numeric([v[k] for v in point_vals.values()])]
    if len(numeric) >= 2:
        written.append(_heat_map(sd, meta, numeric[0], numeric[1], tab, point_vals, rob, floor_fig))
    return written


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)


def _heat_map(sd: SweepDir, meta: dict, ka: str, kb: str, tab: dict, point_vals: dict,
              rob: dict | None, floor_fig: tuple | None) -> Path:
    meets: dict[tuple[int, str], bool] = {}
    if rob is not None and floor_fig is not None:
        vals = {(p, w): float(v) for p, w, v in zip(rob["point"], rob["wire"],
                                                     rob[floor_fig[0]], strict=True)
                if v is not None}
        meets = {(p, w): bool(m) for p, w, m in zip(rob["point"], rob["wire"], rob["meets"],
                                                    strict=True)}
        label, floor = floor_fig[1], floor_fig[2]
    else:
        vals, label, floor = _per_point_wire(tab, "cycle_s"), "cycle time, s", None
    wires = sorted({w for _, w in vals})
    av = sorted({v[ka] for v in point_vals.values()})
    bv = sorted({v[kb] for v in point_vals.values()})
    fig = new_figure(4.6 * max(1, len(wires)), 3.8)
    axes = fig.subplots(1, max(1, len(wires)), squeeze=False)[0]
    for ax, w in zip(axes, wires, strict=False):
        grid = np.full((len(bv), len(av)), np.nan)
        acc: dict[tuple[int, int], list[float]] = defaultdict(list)
        ok: dict[tuple[int, int], list[bool]] = defaultdict(list)
        for (p, ww), v in vals.items():
            if ww != w or p not in point_vals:
                continue
            cell = (bv.index(point_vals[p][kb]), av.index(point_vals[p][ka]))
            acc[cell].append(v)
            if (p, ww) in meets:
                ok[cell].append(meets[(p, ww)])
        for (i, j), got in acc.items():
            grid[i, j] = np.mean(got)
        mesh = ax.pcolormesh(av, bv, grid, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=label)
        if floor is not None and len(av) > 1 and len(bv) > 1 and np.isfinite(grid).sum() > 3:
            ax.contour(av, bv, grid, levels=[floor], colors="w", linewidths=2)
        for i, b in enumerate(bv):
            for j, a in enumerate(av):
                if np.isfinite(grid[i, j]):
                    m = ok.get((i, j))
                    txt = f"{grid[i, j]:.1f}" + (f"\n{sum(m)}/{len(m)} meet" if m else "")
                    ax.text(a, b, txt, ha="center", va="center", fontsize=7, color="w")
        ax.set_xlabel(ka)
        ax.set_ylabel(kb)
        ax.set_title(f"{w or 'run'}" + (f" (contour: floor {floor:g})" if floor is not None else ""))
    return save(fig, sd.root / "plots" / f"map_{_safe(ka)}_{_safe(kb)}.png")
