"""Overlaid displacement traces of several runs, aligned on heating start (``smarig compare``)."""

from __future__ import annotations

from pathlib import Path

from smarig.plots.common import new_figure, save
from smarig.record import RunData


def plot_compare(
    runs: list[RunData], starts_s: list[float], path: str | Path, labels: list[str] | None = None
) -> Path:
    """Displacement (mm) against time since each run's heating start (s)."""
    fig = new_figure(10, 5)
    ax = fig.subplots()
    for i, (run, t0) in enumerate(zip(runs, starts_s, strict=True)):
        label = labels[i] if labels else f"{run.path.name} ({run.mode})"
        ax.plot(run.t - t0, run.col("disp_mm"), lw=1.2, color=f"C{i % 10}", label=label)
    ax.axvline(0.0, color="gray", lw=0.8, ls="--")
    ax.set_xlabel("time since heating start (s)")
    ax.set_ylabel("displacement (mm)")
    ax.set_title("displacement, aligned on heating start")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    return save(fig, path)
