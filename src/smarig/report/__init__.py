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
# column headings: name and unit on two lines, so the 15 cycle columns fit 1280 px
HEADINGS = {
    "heat_on_s": "heat on", "heat_off_s": "heat off", "release_s": "release",
    "T_ab_s": "T_ab", "T_bc_s": "T_bc", "T_cd_s": "T_cd", "T_df_s": "T_df", "cycle_s": "cycle",
    "max_disp_mm": "max disp", "ms_disp_mm": "disp at d", "ms_s": "d (Ms)", "mf_s": "f (Mf)",
    "offset_mm": "offset", "energy_j": "energy", "R_mf_ohm": "R_mf", "R_as_ohm": "R_as",
    "R_af_ohm": "R_af", "R_ms_ohm": "R_ms", "stroke_mm": "stroke",
}
UNITS = {"_s": "s", "_mm": "mm", "_ohm": "ohm", "_j": "J"}

CSS = """body{font-family:sans-serif;max-width:1200px;margin:1.5em auto;padding:0 1em;color:#222;
box-sizing:border-box}
table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:13px}
td,th{border:1px solid #bbb;padding:3px 6px;text-align:right;white-space:nowrap}
th{background:#eee;font-weight:600}td.l,th.l{text-align:left;white-space:normal}
tr.mean td{font-weight:600;background:#f6f6f6}
.scroll{max-width:100%;overflow-x:auto}
img{max-width:100%;height:auto;border:1px solid #ddd}
pre{white-space:pre-wrap;overflow-wrap:anywhere;background:#fafafa;padding:0.5em}
.note{color:#a33}.muted{color:#666}
ul.headline{font-size:15px;line-height:1.5}"""


def _unit(key: str) -> str:
    return next((u for suffix, u in UNITS.items() if key.endswith(suffix)), "")


def _cell(v: object, key: str = "") -> str:
    """One number format per quantity: s and J with 2 decimals, mm 3, ohm 4."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int | float) and not isinstance(v, bool):
        f = float(v)
        if f != f:  # NaN
            return "-"
        unit = _unit(key)
        if unit == "ohm":
            return f"{f:.4f}"
        if unit == "mm":
            return f"{f:.3f}"
        if unit in ("s", "J"):
            return f"{f:.2f}"
        if isinstance(v, int):
            return str(v)
        return f"{f:.4g}"
    return html.escape(str(v))


def _head(key: str) -> str:
    unit = _unit(key)
    name = HEADINGS.get(key, key)
    return html.escape(name) + (f"<br><span class='muted'>{unit}</span>" if unit else "")


def _table(rows: list[dict], keys: tuple[str, ...] | list[str],
           means: list[dict] | None = None, cls: str = "") -> str:
    head = "".join(f"<th{' class=l' if k == 'wire' else ''}>{_head(k)}</th>" for k in keys)

    def row(r: dict, tr: str = "") -> str:
        cells = "".join(
            f"<td{' class=l' if k == 'wire' else ''}>{_cell(r.get(k), k)}</td>" for k in keys)
        return f"<tr{tr}>{cells}</tr>"

    body = "".join(row(r) for r in rows) + "".join(row(m, " class='mean'") for m in means or [])
    return f"<div class='scroll'><table class='{cls}'><tr>{head}</tr>{body}</table></div>"


def _kv_table(d: dict) -> str:
    rows = "".join(
        f"<tr><th class='l'>{html.escape(str(k))}</th><td class='l'>{_cell(v, str(k))}</td></tr>"
        for k, v in d.items()
    )
    return f"<div class='scroll'><table>{rows}</table></div>"


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f"<figure><img alt='{html.escape(alt)}' src='data:image/png;base64,{data}'></figure>"


def _mean_rows(cycles: list[dict]) -> list[dict]:
    """A mean row per wire with more than one cycle, and one over every cycle of a run
    with several wires (the times of day, heat on/off, release, d and f, are not averaged)."""
    from smarig.report.headline import wire_means

    skip = {"heat_on_s", "heat_off_s", "release_s", "ms_s", "mf_s", "b_s"}
    out = []
    for m in wire_means({"cycles": cycles}):
        if m["n"] > 1:
            out.append({k: v for k, v in m.items() if k not in skip} |
                       {"wire": f"mean {m['wire']} ({m['n']})"})
    wires = {c["wire"] for c in cycles}
    if len(wires) > 1:
        from smarig.report.headline import mean_of

        keys = [k for k in CYCLE_KEYS if k not in skip and k != "wire"]
        out.append({"wire": f"mean, all ({len(cycles)})"} | {k: mean_of(cycles, k) for k in keys})
    return out


def _used_phase_resistances(run: RunData) -> tuple[list[dict], str]:
    """The phase resistances a closed-loop run used (its recipe's, usually from an
    include) and where they came from."""
    meta = run.run_meta
    pr = meta.controller.get("phase_resistances") or {}
    rows = []
    for w, p in pr.items():
        if isinstance(p, dict):
            rows.append({"wire": w, "R_mf_ohm": p.get("r_mf_ohm"), "R_as_ohm": p.get("r_as_ohm"),
                         "R_af_ohm": p.get("r_af_ohm"), "R_ms_ohm": p.get("r_ms_ohm"),
                         "stroke_mm": p.get("stroke_mm")})
    source = "the recipe as run"
    rf = meta.recipe_file
    if rows and rf:
        from smarig.errors import SmarigError
        from smarig.recipe import read_yaml

        try:
            inc = (read_yaml(Path(rf)) or {}).get("include")
        except SmarigError:
            inc = None
        if inc:
            names = inc if isinstance(inc, list) else [inc]
            source = f"the recipe {rf}, include {', '.join(map(str, names))}"
        else:
            source = f"the recipe {rf}"
    return rows, source


def build_report(run: RunData) -> str:
    """HTML text of the report of ``run``: headline, run facts, cycle table with means,
    tracking, phase resistances, figures, recipe. A run that recorded fewer than two
    frames (it failed before its first) gets its facts and the reason, no figures."""
    from smarig.analysis.identify import identify_run
    from smarig.analysis.runs import analyze_run
    from smarig.plots import plot_run
    from smarig.report.headline import TRACKING_MODES, headline, quiet_analysis

    title = f"smarig run {run.path.name}"
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>"
        f"<h1>{html.escape(title)}</h1>"
    ]
    meta = run.run_meta
    recipe = meta.recipe
    facts = {
        "mode": run.mode,
        "description": recipe.get("description"),
        "status": run.summary.get("status", "incomplete (no summary.json)"),
        "reason": run.summary.get("reason"),
        "port": meta.port,
        "start time (UTC)": meta.start_time,
        "frames": run.summary.get("frames", len(run.t)),
        "bad frames": run.summary.get("bad_frames"),
        "duration_s": run.summary.get("duration_s"),
        "wires": ", ".join(run.wires),
        "smarig version": meta.smarig_version,
    }
    facts = {k: v for k, v in facts.items() if v not in (None, "")}
    if len(run.t) < 2:
        reason = run.summary.get("reason") or "no frames recorded"
        parts.append("<h2 id='summary'>Summary</h2><p class='note'>The run recorded "
                     f"{len(run.t)} frame(s): it ended before its first frames, so there is "
                     f"nothing to analyse or plot. Reason: {html.escape(str(reason))}</p>")
        parts.append("<h2>Run</h2>" + _kv_table(facts))
        if recipe:
            parts.append("<h2>Recipe as run</h2><pre>" + html.escape(_yamlish(recipe)) + "</pre>")
        parts.append("</body></html>")
        return "\n".join(parts)
    tracking_run = run.mode in TRACKING_MODES
    try:
        with quiet_analysis(tracking_run):
            doc = analyze_run(run)
        lines = headline(doc, run)
    except AnalysisError as exc:
        doc = {"cycles": [], "skipped": [], "tracking": {}, "mode": run.mode}
        lines = [f"analysis not possible: {exc}"]
    parts.append("<h2 id='summary'>Summary</h2><ul class='headline'>"
                 + "".join(f"<li>{html.escape(x)}</li>" for x in lines) + "</ul>")
    parts.append("<h2>Run</h2>" + _kv_table(facts))
    if doc["tracking"]:
        parts.append("<h2 id='tracking'>Tracking</h2>" + _kv_table(doc["tracking"]))
    if not tracking_run:
        parts.append("<h2 id='cycles'>Cycles (thesis chapter 3 criteria)</h2>")
        if doc["cycles"]:
            parts.append(_table(doc["cycles"], CYCLE_KEYS, _mean_rows(doc["cycles"]), "cycles"))
        else:
            parts.append("<p>no analysed cycle</p>")
        for s in doc["skipped"]:
            parts.append(
                f"<p class='note'>skipped {html.escape(s['wire'])} cycle at "
                f"{s['heat_on_s']:.2f} s: {html.escape(s['reason'])}</p>"
            )
    elif doc["cycles"] or doc["skipped"]:
        parts.append(f"<p class='muted'>{len(doc['cycles']) + len(doc['skipped'])} heating "
                     "periods of the tracking controller are not binary cycles: not tabled "
                     "(smarig analyze --cycles lists them).</p>")
    used, source = _used_phase_resistances(run)
    if used:
        parts.append("<h2 id='phase'>Phase resistances used by the run</h2>"
                     f"<p class='muted'>from {html.escape(source)}</p>"
                     + _table(used, PHASE_KEYS, cls="phase"))
    elif doc["cycles"] and run.mode == "binary":
        parts.append("<h2 id='phase'>Phase resistances (thesis chapter 4)</h2>")
        phase_rows = []
        for w in sorted({c["wire"] for c in doc["cycles"]}):
            try:
                phase_rows += [p.as_json() for p in identify_run(run, wires=[w])]
            except AnalysisError as exc:
                parts.append(f"<p class='note'>{html.escape(w)}: {html.escape(str(exc))}</p>")
        if phase_rows:
            parts.append(_table(phase_rows, PHASE_KEYS, cls="phase"))
    parts.append("<h2 id='figures'>Figures</h2>")
    with tempfile.TemporaryDirectory(prefix="smarig-report-") as tmp, \
            quiet_analysis(tracking_run):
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
