"""summary.html of a sweep directory: what was swept, how many points ran, the robustness report.

The robustness report (PRFC, PRDFC) says, per wire, at how many points the
recipe meets its floors (:mod:`smarig.analysis.floors`), at each combination of
the varied grid values how many of its points (seeds and Monte Carlo draws
pooled) meet them and why the others fail, the range of every key over the
points that meet them, and the failing points with their values and reasons
(cut, creep, overheat, slow, latency, rmse). It reads only the
sweep's files.
"""

from __future__ import annotations

import html
import json
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

from smarig.sweep.store import SweepDir, read_table

MAX_LISTED = 50  # failing points listed per wire
MAX_CELLS = 400  # grid cells tabulated per wire


def robustness(root: str | Path) -> dict[str, Any]:
    """The robustness report as data: per wire, points meeting / failing, key ranges, causes."""
    sd = SweepDir(root)
    meta = sd.meta()
    keys = [k["name"] for k in meta["keys"]]
    path = sd.find_table("robustness")
    if path is None:
        return {}
    rob = read_table(path)
    grid_keys = [k for k, g in meta["spec"]["grid"].items() if len(g["values"]) > 1]
    out: dict[str, Any] = {}
    by_wire: dict[str, list[int]] = defaultdict(list)
    for i, w in enumerate(rob["wire"]):
        by_wire[w or ""].append(i)
    for w, rows in sorted(by_wire.items()):
        meets = [i for i in rows if rob["meets"][i]]
        fails = [i for i in rows if not rob["meets"][i]]
        ranges: dict[str, tuple[Any, ...]] = {}
        for k in keys:
            vals = [rob[k][i] for i in meets if rob[k][i] is not None]
            if vals and all(isinstance(v, (int, float)) for v in vals):
                ranges[k] = (min(vals), max(vals))
            elif vals:
                ranges[k] = tuple(sorted({str(v) for v in vals}))
        causes: Counter[str] = Counter()
        for i in fails:
            for c in (rob["why"][i] or "unknown").split(","):
                causes[c] += 1
        # where on the grid: per combination of the grid keys that vary (the seeds and
        # the Monte Carlo draws pooled), how many of its points meet the floors
        cells: dict[tuple, dict[str, Any]] = {}
        for i in rows:
            combo = tuple(rob[k][i] for k in grid_keys)
            c = cells.setdefault(combo, {"meets": 0, "points": 0, "why": Counter()})
            c["points"] += 1
            c["meets"] += bool(rob["meets"][i])
            for why in filter(None, (rob["why"][i] or "").split(",")):
                c["why"][why] += 1
        out[w] = {
            "points": len(rows),
            "meets": len(meets),
            "meets_ranges": ranges,
            "grid": [{**dict(zip(grid_keys, combo, strict=True)),
                      "meets": f"{c['meets']}/{c['points']}",
                      "why": ", ".join(f"{k} {n}" for k, n in sorted(c["why"].items()))}
                     for combo, c in sorted(cells.items(), key=lambda kv: str(kv[0]))],
            "fail_causes": dict(causes),
            "failing": [{"point": rob["point"][i], **{k: rob[k][i] for k in keys},
                         "why": rob["why"][i], "detail": rob["detail"][i]}
                        for i in sorted(fails, key=lambda i: rob["point"][i])],
        }
    return out


def _table(rows: list[dict[str, Any]], cols: list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_fmt(r.get(c)))}</td>" for c in cols) + "</tr>"
        for r in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def write_summary(root: str | Path) -> Path:
    """Write ``summary.html`` (plots linked from ``plots/``); its path."""
    sd = SweepDir(root)
    meta = sd.meta()
    keys = [k["name"] for k in meta["keys"]]
    n_points = meta["spec"]["n_points"]
    done = sd.done()
    statuses: Counter[str] = Counter()
    tpath = sd.find_table("table")
    if tpath is not None:
        t = read_table(tpath, ["point", "status"])
        statuses = Counter(dict(zip(t["point"], t["status"], strict=True)).values())
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>sweep {html.escape(sd.root.name)}</title>",
        "<style>body{font-family:sans-serif;max-width:75em;margin:1em auto}"
        "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #ccc;"
        "padding:2px 6px;text-align:right}img{max-width:100%}</style></head><body>",
        f"<h1>Sweep of {html.escape(meta['mode'])}: {html.escape(meta['recipe'])}</h1>",
        f"<p>{len(done)} of {n_points} points done"
        + (" (interrupted: run the same command to resume)" if len(done) < n_points else "")
        + "; run status: " + html.escape(", ".join(f"{k} {v}" for k, v in statuses.items()))
        + f"; simulation path: {html.escape(meta['path'])} (sim:// through the runner); "
        f"smarig {html.escape(meta['smarig_version'])}.</p>",
        "<h2>Swept</h2><pre>" + html.escape(json.dumps(meta["spec"], indent=1)) + "</pre>",
    ]
    rep = robustness(root)
    if rep:
        floors = ("at least 20 % faster than binary (eq. 4-8) and T_cd at most 4 s, per wire"
                  if meta["mode"] == "prfc" else "RMSE at most 1.5 x the displacement PI's")
        parts.append(f"<h2>Robustness</h2><p>Floors: {floors}; no cut, no creep over 0.05 mm "
                     "in a hold, no held wire above its Af (docs/sweeps.md).</p>")
        for w, r in rep.items():
            parts.append(f"<h3>{html.escape(w or 'run')}: meets its floors at {r['meets']} of "
                         f"{r['points']} points</h3>")
            if r["meets_ranges"]:
                parts.append("<p>Where it meets them: " + html.escape("; ".join(
                    f"{k} {v[0]}..{v[1]}" if len(v) == 2 and not isinstance(v[0], str)
                    else f"{k} {', '.join(map(str, v))}" for k, v in r["meets_ranges"].items()))
                    + "</p>")
            if r["grid"] and len(r["grid"]) <= MAX_CELLS and len(r["grid"][0]) > 2:
                gk = [k for k in r["grid"][0] if k not in ("meets", "why")]
                parts.append("<p>Points meeting the floors at each grid value (seeds and "
                             "draws pooled), and why the others fail:</p>")
                parts.append(_table(r["grid"], [*gk, "meets", "why"]))
            if r["fail_causes"]:
                parts.append("<p>Why it fails: " + html.escape(", ".join(
                    f"{c} at {n} points" for c, n in sorted(r["fail_causes"].items()))) + "</p>")
                parts.append(_table(r["failing"][:MAX_LISTED], ["point", *keys, "why", "detail"]))
                if len(r["failing"]) > MAX_LISTED:
                    parts.append(f"<p>... and {len(r['failing']) - MAX_LISTED} more "
                                 "(robustness table).</p>")
    plots = sorted((sd.root / "plots").glob("*.png")) if (sd.root / "plots").is_dir() else []
    if plots:
        parts.append("<h2>Plots</h2>")
        parts += [f"<p><img src='plots/{html.escape(p.name)}' alt='{html.escape(p.stem)}'></p>"
                  for p in plots]
    tables = [p.name for p in (sd.find_table("table"), sd.find_table("robustness")) if p]
    parts.append("<p>Tables: " + html.escape(", ".join(tables)) + " (one row per point and "
                 "cycle / per point and wire; sort by point).</p></body></html>")
    path = sd.root / "summary.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
