"""One self-contained HTML report of a run (figures embedded as base64 PNG, tables inline)."""

from __future__ import annotations

import base64
import html
import logging
import tempfile
from pathlib import Path

from smarig.errors import AnalysisError
from smarig.record import RunData

log = logging.getLogger(__name__)

CYCLE_KEYS = (
    "wire",
    "heat_on_s",
    "heat_off_s",
    "release_s",
    "T_ab_s",
    "T_bc_s",
    "T_cd_s",
    "T_df_s",
    "cycle_s",
    "max_disp_mm",
    "ms_disp_mm",
    "ms_s",
    "mf_s",
    "offset_mm",
    "energy_j",
)
PHASE_KEYS = ("wire", "R_mf_ohm", "R_as_ohm", "R_af_ohm", "R_ms_ohm", "stroke_mm")

CSS = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #bbb;padding:3px 8px;
text-align:right}th{background:#eee}td.l,th.l{text-align:left}img{max-width:100%;border:1px solid #ddd}
.note{color:#a33}"""


def _cell(v: object, key: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if key.endswith("_ohm"):
            return f"{v:.4f}"
        if key.endswith("_mm"):
            return f"{v:.3f}"
        return f"{v:.2f}" if abs(v) >= 10 else f"{v:.3g}"
    return html.escape(str(v))


def _table(rows: list[dict], keys: tuple[str, ...] | list[str]) -> str:
    head = "".join(f"<th>{html.escape(k)}</th>" for k in keys)
    body = "".join(
        "<tr>" + "".join(f"<td>{_cell(r.get(k), k)}</td>" for k in keys) + "</tr>" for r in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def _kv_table(d: dict) -> str:
    rows = "".join(
        f"<tr><th class='l'>{html.escape(str(k))}</th><td class='l'>{_cell(v, str(k))}</td></tr>"
        for k, v in d.items()
    )
    return f"<table>{rows}</table>"


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f"<p><img alt='{html.escape(alt)}' src='data:image/png;base64,{data}'></p>"


def build_report(run: RunData) -> str:
    """HTML text of the report of ``run``: run facts, cycle table, tracking, phase resistances, figures."""
    from smarig.analysis.identify import identify_run
    from smarig.analysis.runs import analyze_run
    from smarig.plots import plot_run

    title = f"smarig run {run.path.name}"
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>"
    ]
    recipe = run.meta.get("recipe", {}) if isinstance(run.meta.get("recipe"), dict) else {}
    facts = {
        "mode": run.mode,
        "description": recipe.get("description"),
        "status": run.summary.get("status"),
        "reason": run.summary.get("reason"),
        "port": run.meta.get("port"),
        "start time (UTC)": run.meta.get("start_time"),
        "frames": run.summary.get("frames", len(run.t)),
        "bad frames": run.summary.get("bad_frames"),
        "duration (s)": run.summary.get("duration_s"),
        "wires": ", ".join(run.wires),
        "smarig version": run.meta.get("smarig_version"),
    }
    parts.append("<h2>Run</h2>" + _kv_table({k: v for k, v in facts.items() if v is not None}))
    try:
        doc = analyze_run(run)
    except AnalysisError as exc:
        doc = {"cycles": [], "skipped": [], "tracking": {}}
        parts.append(f"<p class='note'>analysis not possible: {html.escape(str(exc))}</p>")
    parts.append("<h2>Cycles (thesis chapter 3 criteria)</h2>")
    parts.append(_table(doc["cycles"], CYCLE_KEYS) if doc["cycles"] else "<p>no analysed cycle</p>")
    for s in doc["skipped"]:
        parts.append(
            f"<p class='note'>skipped {html.escape(s['wire'])} cycle at {s['heat_on_s']:.2f} s: "
            f"{html.escape(s['reason'])}</p>"
        )
    if doc["tracking"]:
        parts.append("<h2>Tracking</h2>" + _kv_table(doc["tracking"]))
    if doc["cycles"]:
        parts.append("<h2>Phase resistances (thesis chapter 4)</h2>")
        phase_rows = []
        for w in sorted({c["wire"] for c in doc["cycles"]}):
            try:
                phase_rows += [p.as_json() for p in identify_run(run, wires=[w])]
            except AnalysisError as exc:
                parts.append(f"<p class='note'>{html.escape(w)}: {html.escape(str(exc))}</p>")
        if phase_rows:
            parts.append(_table(phase_rows, PHASE_KEYS))
    parts.append("<h2>Figures</h2>")
    with tempfile.TemporaryDirectory(prefix="smarig-report-") as tmp:
        for p in plot_run(run, tmp, doc):
            parts.append(f"<h3>{html.escape(p.stem)}</h3>" + _img(p, p.stem))
    if recipe:
        parts.append("<h2>Recipe as run</h2><pre>" + html.escape(_yamlish(recipe)) + "</pre>")
    parts.append("</body></html>")
    return "\n".join(parts)


def _yamlish(d: object, indent: int = 0) -> str:
    """Readable nested dump of the recipe (indentation like YAML)."""
    pad = "  " * indent
    if isinstance(d, dict):
        return "\n".join(
            f"{pad}{k}:"
            + ("\n" + _yamlish(v, indent + 1) if isinstance(v, (dict, list)) and v else f" {v}")
            for k, v in d.items()
        )
    if isinstance(d, list):
        return "\n".join(
            f"{pad}- "
            + (_yamlish(v, indent + 1).lstrip() if isinstance(v, (dict, list)) else str(v))
            for v in d
        )
    return f"{pad}{d}"


def write_report(run: RunData, path: str | Path) -> Path:
    """Write :func:`build_report` to ``path`` and return it."""
    path = Path(path)
    path.write_text(build_report(run), encoding="utf-8")
    return path


__all__ = ["build_report", "write_report"]
