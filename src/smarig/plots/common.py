"""Shared plotting helpers: Agg figures without pyplot, colours, point labels."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

DPI = 100
WIRE_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
POINT_STYLE = {
    "a": "tab:green",
    "b": "tab:olive",
    "c": "tab:red",
    "d": "tab:purple",
    "f": "tab:brown",
}
POINT_OFFSET = {
    "a": (-14, 6),
    "b": (5, -14),
    "c": (5, 6),
    "d": (5, 6),
    "f": (6, -15),
}  # label offsets, points: a and f sit at the same corner of a closed loop, so their
# labels go to opposite sides


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure with an Agg canvas (no global backend, no pyplot state)."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG (atomically: a reader never sees half a file) and return the path."""
    path = Path(path)
    # A unique temporary name: two commands writing the same figure at once must not
    # take each other's temporary file (the last replace wins, both succeed).
    fd, name = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp.png", dir=path.parent or ".")
    tmp = Path(name)
    try:
        os.fchmod(fd, 0o644)  # mkstemp's 0600 would hide the figure from the other lab users
        with os.fdopen(fd, "wb") as f:
            fig.savefig(f, dpi=DPI, format="png")
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def colour(k: int) -> str:
    return WIRE_COLOURS[k % len(WIRE_COLOURS)]


def cycle_points(fig_dict: dict[str, float]) -> dict[str, float]:
    """Times of the thesis's points a, b, c, d, f of one analysed cycle (s)."""
    return {
        "a": fig_dict["heat_on_s"],
        "b": fig_dict["b_s"],
        "c": fig_dict["heat_off_s"],
        "d": fig_dict["ms_s"],
        "f": fig_dict["mf_s"],
    }


def at(t: np.ndarray, y: np.ndarray, t0: float) -> float:
    """``y`` linearly interpolated at ``t0`` (finite samples only)."""
    ok = np.isfinite(y)
    return float(np.interp(t0, t[ok], y[ok])) if np.any(ok) else float("nan")
