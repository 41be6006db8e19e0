"""Read a run directory back (analysis, plots, reports)."""

from __future__ import annotations

import csv
import io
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


def _text(path: Path) -> str:
    """The file's UTF-8 text, or AnalysisError naming the file and the damaged byte."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise AnalysisError(
            f"{path}: damaged: not UTF-8 text at byte {exc.start} ({exc.reason}); "
            "a run's files are plain text"
        ) from None
    except OSError as exc:
        raise AnalysisError(f"{path}: cannot read: {exc.strerror or exc}") from None


def _mapping(value: Any, path: Path) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise AnalysisError(f"{path}: damaged: expected a mapping, got {type(value).__name__}")
    return value


def read_run(path: str | Path) -> RunData:
    """Read frames.csv (dropping a torn last row), run.yaml, summary.json, events.csv.

    Raises AnalysisError naming the file (and the line and column of frames.csv)
    when a file is damaged: not UTF-8, not valid YAML/JSON, or a frames.csv cell
    that is not a number in a numeric column.
    """
    path = Path(path)
    frames = path / "frames.csv"
    if not frames.exists():
        raise AnalysisError(f"{path}: not a run directory (no frames.csv)")
    rows = list(csv.reader(io.StringIO(_text(frames), newline="")))
    if not rows:
        raise AnalysisError(f"{frames}: empty file (no header)")
    header = rows[0]
    lines = [(i + 2, r) for i, r in enumerate(rows[1:]) if len(r) == len(header)]
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        if _is_string(name):
            cols[name] = np.array([r[j] for _, r in lines], dtype=str)
            continue
        out = np.empty(len(lines), dtype=float)
        for k, (line, r) in enumerate(lines):
            x = r[j]
            try:
                out[k] = float(x) if x else np.nan
            except ValueError:
                raise AnalysisError(
                    f"{frames}:{line}: damaged: column {name!r} holds {x[:20]!r}, not a number"
                ) from None
        cols[name] = out
    meta: dict[str, Any] = {}
    if (path / "run.yaml").exists():
        try:
            meta = _mapping(yaml.safe_load(_text(path / "run.yaml")), path / "run.yaml")
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            at = f":{mark.line + 1}" if mark is not None else ""
            raise AnalysisError(f"{path / 'run.yaml'}{at}: damaged: not valid YAML") from None
    summary: dict[str, Any] = {}
    if (path / "summary.json").exists():
        try:
            summary = _mapping(json.loads(_text(path / "summary.json")), path / "summary.json")
        except json.JSONDecodeError as exc:
            raise AnalysisError(
                f"{path / 'summary.json'}:{exc.lineno}: damaged: not valid JSON ({exc.msg})"
            ) from None
    events: list[dict[str, Any]] = []
    if (path / "events.csv").exists():
        for ev in csv.DictReader(io.StringIO(_text(path / "events.csv"), newline="")):
            if ev.get("t_s"):
                try:
                    t_s = float(ev["t_s"])
                except (TypeError, ValueError):
                    continue
                events.append({**ev, "t_s": t_s})
    wires = [h[: -len("_r_ohm")] for h in header if h.endswith("_r_ohm") and not h.endswith("_r_raw_ohm")]
    return RunData(path, cols, meta, summary, events, wires)
