"""Read a run directory back (analysis, plots, reports)."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from smarig.errors import AnalysisError
from smarig.record.meta import RunMeta

STRING_SUFFIXES = ("_state",)
STRING_COLUMNS = ("state",)


@dataclass
class RunData:
    """A recorded run.

    Attributes
    ----------
    path : Path
    columns : dict of str to ndarray
        Numeric columns as float arrays (empty cells are nan); state columns
        as arrays of str.
    meta : dict
        run.yaml (empty if missing: a run killed before writing it).
    summary : dict
        summary.json (empty if missing: a killed run).
    events : list of dict
        events.csv rows: ``t_s`` (float), ``wire``, ``kind``, ``detail``.
    wires : list of str
    """

    path: Path
    columns: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)
    wires: list[str] = field(default_factory=list)

    @property
    def run_meta(self) -> RunMeta:
        """run.yaml as a typed record (:class:`smarig.record.meta.RunMeta`)."""
        return RunMeta.from_dict(self.meta, f"{self.path}/run.yaml")

    @property
    def mode(self) -> str:
        mode = self.run_meta.mode
        return "unknown" if mode is None else mode

    @property
    def t(self) -> np.ndarray:
        return self.columns["t_s"]

    def col(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise AnalysisError(f"{self.path}/frames.csv: no column {name!r}") from None

    def wire(self, wire: str, quantity: str) -> np.ndarray:
        return self.col(f"{wire}_{quantity}")


def _is_string(col: str) -> bool:
    return col in STRING_COLUMNS or col.endswith(STRING_SUFFIXES)


def read_run(path: str | Path) -> RunData:
    """Read frames.csv (dropping a torn last row), run.yaml, summary.json, events.csv."""
    path = Path(path)
    frames = path / "frames.csv"
    if not frames.exists():
        raise AnalysisError(f"{path}: not a run directory (no frames.csv)")
    with open(frames, encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise AnalysisError(f"{frames}: empty file (no header)")
    header = rows[0]
    body = [r for r in rows[1:] if len(r) == len(header)]
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        raw = [r[j] for r in body]
        if _is_string(name):
            cols[name] = np.array(raw, dtype=str)
        else:
            cols[name] = np.array([float(x) if x else np.nan for x in raw], dtype=float)
    meta: dict[str, Any] = {}
    if (path / "run.yaml").exists():
        meta = yaml.safe_load((path / "run.yaml").read_text(encoding="utf-8")) or {}
    summary: dict[str, Any] = {}
    if (path / "summary.json").exists():
        summary = json.loads((path / "summary.json").read_text(encoding="utf-8"))
    events: list[dict[str, Any]] = []
    if (path / "events.csv").exists():
        with open(path / "events.csv", encoding="utf-8", newline="") as f:
            for r in csv.DictReader(f):
                if r.get("t_s"):
                    try:
                        t_s = float(r["t_s"])
                    except ValueError:
                        continue
                    events.append({**r, "t_s": t_s})
    wires = [h[: -len("_r_ohm")] for h in header if h.endswith("_r_ohm") and not h.endswith("_r_raw_ohm")]
    return RunData(path, cols, meta, summary, events, wires)
