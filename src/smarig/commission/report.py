"""The HTML report of a commissioning: every pulse of every wire, the chosen one, the hold scan.

Self-contained (figures embedded as base64 PNG), in the style of ``smarig report``.
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from smarig.record import read_run
from smarig.report import CSS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from smarig.commission.procedure import CommissionResult, WireOutcome


def _png(fig: Figure) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _wire_figure(o: WireOutcome) -> str:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 6.5))
    ax_d, ax_r = fig.subplots(2, 1, sharex=True)
    for r, d in o.pulses:
        run = read_run(d)
        t, disp = run.t, run.col("disp_mm")
        lw = 2.2 if o.chosen is not None and r.heat_s == o.chosen.heat_s else 1.0
        ax_d.plot(t, disp, lw=lw, label=f"{r.heat_s:g} s: {r.stroke_mm:.3f} mm")
        ax_r.plot(t, run.wire(o.wire, "r_ohm"), lw=lw)
    if o.phase is not None:
        for v, name in ((o.phase.r_as_ohm, "R_as"), (o.phase.r_af_ohm, "R_af"),
                        (o.phase.r_ms_ohm, "R_ms"), (o.phase.r_mf_ohm, "R_mf")):
            ax_r.axhline(v, color="0.5", lw=0.6, ls="--")
            ax_r.text(0.99, v, name, transform=ax_r.get_yaxis_transform(), ha="right",
                      va="bottom", fontsize=8, color="0.3")
    ax_d.set_ylabel("displacement, mm")
    ax_r.set_ylabel(f"{o.wire} resistance, ohm")
    ax_r.set_xlabel("time since the run's first frame, s")
    ax_d.legend(fontsize=8, title="pulse: stroke (bold: chosen)")
    ax_d.grid(alpha=0.3)
    ax_r.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def _hold_figure(o: WireOutcome, hold_run: Path) -> str:
    from matplotlib.figure import Figure

    run = read_run(hold_run)
    t = run.t
    fig = Figure(figsize=(11, 4.5))
    ax_d, ax_u = fig.subplots(2, 1, sharex=True)
    ax_d.plot(t, run.col("disp_mm"), lw=1)
    ax_d.set_ylabel("displacement, mm")
    ax_u.plot(t, run.wire(o.wire, "duty"), lw=1, color="C3")
    if np.isfinite(o.hold_duty):
        ax_u.axhline(o.hold_duty, color="k", lw=0.8, ls="--", label=f"balance {o.hold_duty:.2f}")
        ax_u.legend(fontsize=8)
    ax_u.set_ylim(0, max(5.0, 1.5 * (o.catch_duty if np.isfinite(o.catch_duty) else 60)))
    ax_u.set_ylabel("duty, counts")
    ax_u.set_xlabel("time, s")
    for a in (ax_d, ax_u):
        a.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def build_report(result: CommissionResult) -> str:
    e = html.escape
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>commissioning "
             f"{e(str(result.out))}</title><style>{CSS}</style></head><body>",
             f"<h1>Commissioning: {e(str(result.out))}</h1>",
             f"<p>Rig device time {result.device_s:.0f} s ({result.device_s / 60:.1f} min).</p>"]
    for o in result.wires:
        parts.append(f"<h2>{e(o.wire)}</h2>")
        rows = "".join(
            f"<tr><td>{r.heat_s:g}</td><td>{r.stroke_mm:.4f}</td><td class='l'>"
            f"{'major loop' if r.major else e(r.note[:140])}</td><td class='l'>{e(str(d))}</td></tr>"
            for r, d in o.pulses)
        parts.append("<table><tr><th>pulse, s</th><th>stroke, mm</th><th class='l'>identify"
                     f"</th><th class='l'>run</th></tr>{rows}</table>")
        sec = o.section
        if sec:
            ph = sec["phase_resistances"]
            parts.append(
                f"<p>Heating time <b>{sec['heat_s']:g} s</b>; R_mf {ph['r_mf_ohm']:.4f}, R_as "
                f"{ph['r_as_ohm']:.4f}, R_af {ph['r_af_ohm']:.4f}, R_ms {ph['r_ms_ohm']:.4f} ohm; "
                f"stroke {ph['stroke_mm']:.3f} mm; hold duty <b>{sec['hold_duty']:.2f}</b> counts "
                f"(the catch alone: {o.catch_duty:.2f}); {o.device_s:.0f} s of device time.</p>")
        parts.append(f"<img alt='pulses of {e(o.wire)}' src='data:image/png;base64,"
                     f"{_wire_figure(o)}'>")
        if o.hold_run is not None:
            steps = "".join(f"<li>{s['t_s']:.1f} s: {e(s['detail'])}</li>" for s in o.scan_steps)
            checks = "".join(f"<li>{c['t_s']:.1f} s: {e(c['detail'])}</li>" for c in o.checks)
            parts.append(f"<h3>Hold scan</h3><ul>{steps}</ul>"
                         + (f"<p>Scan's estimate {o.scan_duty:.2f} counts, checked in PRFC's "
                            f"first hold (60 s):</p><ul>{checks}</ul>" if o.checks else "")
                         + f"<img alt='hold scan of {e(o.wire)}' "
                         f"src='data:image/png;base64,{_hold_figure(o, o.hold_run)}'>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(result: CommissionResult, path: str | Path) -> Path:
    p = Path(path)
    p.write_text(build_report(result), encoding="utf-8")
    return p
