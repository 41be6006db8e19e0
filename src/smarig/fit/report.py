"""Fit report: a text table and a figure (measured against fitted, over time and as loops)."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from smarig.fit.core import FitResult
from smarig.fit.data import FitData, FitError
from smarig.fit.replay import replay

log = logging.getLogger(__name__)


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return str(v)
    return f"{v:.5g}"


def text_report(result: FitResult) -> str:
    """Human-readable summary: per-run residuals, each free parameter, warnings."""
    out = [
        f"fit of {len(result.runs)} run(s): reduced chi-square {result.reduced_chi2:.3f}, "
        f"{result.nfev} evaluations, {result.elapsed_s:.1f} s; start costs "
        + ", ".join(f"{c:.5g}" for c in result.start_costs)
    ]
    for r in result.runs:
        out.append(
            f"  {r.source}: {r.n_frames} frames, RMS displacement {r.rms_disp_mm * 1e3:.2f} µm "
            f"(noise {r.sigma_disp_mm * 1e3:.2f} µm), RMS resistance {r.rms_r_ohm * 1e3:.2f} mohm "
            f"(noise {r.sigma_r_ohm * 1e3:.2f} mohm), offset {r.offset_mm * 1e3:+.2f} µm"
        )
    out.append(
        f"  {'parameter':<20} {'fitted':>12} {'std error':>11} {'rel':>7} {'base':>12}  status"
    )
    for e in result.estimates:
        rel = e.sigma / abs(e.value) if e.value != 0 and math.isfinite(e.sigma) else math.inf
        status = (
            "FIXED (undetermined)"
            if e.fixed
            else "at bound"
            if e.at_bound
            else "ok"
            if e.determined
            else "UNDETERMINED"
        )
        out.append(
            f"  {e.name:<20} {_fmt(e.value):>12} {_fmt(e.sigma):>11} {rel:7.1%} "
            f"{_fmt(e.base):>12}  {status}"
        )
    for a, b, rho in result.correlations:
        out.append(f"  correlated: {a} ~ {b} ({rho:+.3f})")
    for w in result.warnings:
        out.append(f"  warning: {w}")
    out.append(
        "  (standard errors are local, from the Jacobian at this optimum: equally good fits "
        "with other parameters may exist; see docs/fitting.md, Limits)"
    )
    return "\n".join(out)


def figure(result: FitResult, runs: Sequence[FitData], path: str | Path) -> Path:
    """PNG: per run, displacement and resistance over time (measured, fitted) and the loops.

    The loops are displacement against the heating voltage 5 duty / 255 (the
    chapter 6 figure; for on-off heating, which would draw two vertical lines, the
    fitted temperature and austenite fraction over time instead) and resistance
    against displacement (chapter 4).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    n = len(runs)
    fig, axes = plt.subplots(n, 4, figsize=(18, 3.6 * n), squeeze=False)
    for k, (d, rf) in enumerate(zip(runs, result.runs, strict=True)):
        rp = replay(result.wire, d, full=True)
        dm = rp.disp_mm + rf.offset_mm
        m = np.isfinite(d.r_ohm)
        a = axes[k]
        a[0].plot(d.t_s, d.disp_mm, ".", ms=1.5, color="0.5", label="measured")
        a[0].plot(d.t_s, dm, "-", lw=1.0, color="C0", label="fitted")
        a[0].set(
            xlabel="t (s)",
            ylabel="displacement (mm)",
            title=f"{Path(d.source).name}: RMS {rf.rms_disp_mm * 1e3:.1f} µm",
        )
        a[0].legend(loc="upper right", fontsize=8)
        a[1].plot(d.t_s[m], d.r_ohm[m], ".", ms=1.5, color="0.5", label="measured")
        a[1].plot(d.t_s, rp.r_ohm, "-", lw=1.0, color="C1", label="fitted")
        a[1].set(
            xlabel="t (s)", ylabel="resistance (ohm)", title=f"RMS {rf.rms_r_ohm * 1e3:.2f} mohm"
        )
        a[1].legend(loc="upper right", fontsize=8)
        v = d.volts
        if len(np.unique(np.round(v[np.isfinite(v)], 3))) > 3:
            a[2].plot(v, d.disp_mm, ".", ms=1.5, color="0.5", label="measured")
            a[2].plot(v, dm, "-", lw=0.8, color="C0", label="fitted")
            a[2].set(
                xlabel="heating voltage 5 duty/255 (V)",
                ylabel="displacement (mm)",
                title="displacement-voltage loops",
            )
            a[2].legend(loc="upper left", fontsize=8)
        else:
            # on-off heating (binary, PRFC): a displacement-voltage plot would be two vertical
            # lines, so this panel shows the fitted wire temperature and austenite fraction
            a[2].plot(d.t_s, rp.temperature_c, "-", lw=1.0, color="C3", label="temperature (fit)")
            a[2].set(xlabel="t (s)", ylabel="temperature (°C)",
                     title="fitted wire temperature (on-off heating: no voltage loop)")
            tw = a[2].twinx()
            tw.plot(d.t_s, rp.xi, "-", lw=0.8, color="C2", label="austenite fraction (fit)")
            tw.set_ylim(-0.05, 1.05)
            tw.set_ylabel("austenite fraction")
            h1, l1 = a[2].get_legend_handles_labels()
            h2, l2 = tw.get_legend_handles_labels()
            a[2].legend(h1 + h2, l1 + l2, loc="upper right", fontsize=8)
        a[3].plot(d.disp_mm[m], d.r_ohm[m], ".", ms=1.5, color="0.5", label="measured")
        a[3].plot(dm, rp.r_ohm, "-", lw=0.8, color="C1", label="fitted")
        a[3].set(
            xlabel="displacement (mm)",
            ylabel="resistance (ohm)",
            title="resistance-displacement loop",
        )
        a[3].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise FitError(f"{path}: cannot write the report figure: {exc}") from exc
    finally:
        plt.close(fig)
    return path
