"""The sweep directory: its description, points, records and streamed tables.

Layout (docs/sweeps.md)::

    SWEEP/
      sweep.json            what was swept, over which recipe, how (checked on resume)
      points.jsonl          the expanded points, one JSON object a line, in id order
      records/000012.json   one compact record per finished point
      table.parquet         every analyze figure: one row per point and analysed cycle
      robustness.parquet    PRFC/PRDFC floors: one row per point and wire
      runs/000012/          the point's run directories (only with --keep-runs)
      plots/, summary.html  written at the end (smarig.plots.sweep, smarig.report.sweep)

The tables are CSV (``table.csv``, ``robustness.csv``) when pyarrow is missing
or ``--table-format csv`` is asked. Rows are written as points finish (in
that order: sort by ``point``), in batches, to ``NAME.tmp``, which replaces
``NAME`` when the sweep stops (normally or by Ctrl-C). A resumed sweep writes
the records it already has first, so a table always holds exactly the
finished points.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

from smarig.sweep.spec import SweepError

ROW_BATCH = 256  # rows buffered before they go to disk

RUN_COLUMNS = ("path", "status", "reason", "frames", "duration_s")


def cycle_keys() -> tuple[str, ...]:
    """Keys of one ``cycles`` object of ``smarig analyze --json``, in its order."""
    from smarig.analysis.cycle import CycleFigures

    return ("wire", *(f.name for f in fields(CycleFigures)), "energy_j")


def tracking_keys() -> tuple[str, ...]:
    from smarig.analysis.tracking import TrackingFigures

    return tuple(f.name for f in fields(TrackingFigures))


FLOOR_COLUMNS = (
    "wire", "meets", "why", "n_cycles", "binary_cycle_s", "cycle_s", "gain_pct", "t_cd_max_s",
    "rmse_mm", "baseline_rmse_mm", "rmse_ratio", "hold_t_max_c", "creep_mm", "detail",
)  # fmt: skip
_STRING = {"path", "status", "reason", "mode", "run", "wire", "why", "detail", "skipped",
           "tracking.cooling_error"}
_INT = {"point", "frames", "cycle", "n_skipped", "n_cycles", "seed"}
_BOOL = {"meets"}


def table_columns(key_names: Sequence[str]) -> list[str]:
    """Columns of table.parquet: the point, its keys, the run, then analyze --json flattened."""
    return ["point", *key_names, *RUN_COLUMNS, "mode", "run", "cycle", *cycle_keys(),
            "n_skipped", "skipped", *(f"tracking.{k}" for k in tracking_keys())]


def floor_columns(key_names: Sequence[str]) -> list[str]:
    return ["point", *key_names, "status", *FLOOR_COLUMNS]


def _base(rec: Mapping[str, Any], key_names: Sequence[str], key_types: Mapping[str, str]) -> dict:
    row: dict[str, Any] = {"point": rec["point"]}
    for k in key_names:
        v = rec["values"].get(k)
        row[k] = json.dumps(v) if key_types.get(k) == "string" and v is not None else v
    return row


def table_rows(rec: Mapping[str, Any], key_names: Sequence[str],
               key_types: Mapping[str, str]) -> list[dict[str, Any]]:
    """Rows of table.parquet for one record (one row when nothing was analysed)."""
    row = _base(rec, key_names, key_types)
    row.update({c: rec.get(c) for c in RUN_COLUMNS})
    doc = rec.get("analyze") or {}
    row["mode"] = doc.get("mode", rec.get("mode"))
    row["run"] = doc.get("run", "")
    skipped = doc.get("skipped", [])
    row["n_skipped"] = len(skipped)
    reasons = [f"{s['wire']} at {s['heat_on_s']:g} s: {s['reason']}" for s in skipped]
    if doc.get("error"):
        reasons.append(doc["error"])
    row["skipped"] = "; ".join(reasons)
    for k, v in (doc.get("tracking") or {}).items():
        row[f"tracking.{k}"] = v
    cycles = doc.get("cycles", [])
    if not cycles:
        return [row]
    out: list[dict[str, Any]] = []
    seen: dict[Any, int] = {}
    for c in cycles:
        n = seen.get(c["wire"], 0)
        seen[c["wire"]] = n + 1
        out.append({**row, "cycle": n, **c})
    return out


def floor_rows(rec: Mapping[str, Any], key_names: Sequence[str],
               key_types: Mapping[str, str]) -> list[dict[str, Any]]:
    """Rows of robustness.parquet for one record (one ``error`` row when it did not run)."""
    row = _base(rec, key_names, key_types)
    row["status"] = rec.get("status")
    floors = rec.get("floors")
    if not floors:
        return [{**row, "wire": "", "meets": False, "why": "error" if rec.get("status") == "error"
                 else "no baseline", "detail": rec.get("reason", "")}]
    return [{**row, **{k: f.get(k) for k in FLOOR_COLUMNS}} for f in floors]


def key_types(spec_desc: Mapping[str, Any]) -> dict[str, str]:
    """Column type of each swept key: ``int``, ``float`` or ``string`` (JSON text)."""
    out: dict[str, str] = {"seed": "int"}
    for name, g in spec_desc["grid"].items():
        vals = g["values"]
        if all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
            out[name] = "int"
        elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            out[name] = "float"
        else:
            out[name] = "string"
    for name in spec_desc["vary"]:
        out[name] = "float"
    return out


def have_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


class TableWriter:
    """Streams rows (dicts) to ``path`` (.parquet or .csv) through ``path.tmp``."""

    def __init__(self, path: Path, columns: Sequence[str], types: Mapping[str, str]) -> None:
        self.path = path
        self.tmp = path.with_name(path.name + ".tmp")
        self.columns = list(columns)
        self.types = dict(types)
        self.rows = 0
        self._buf: list[dict[str, Any]] = []
        self._parquet = path.suffix == ".parquet"
        if self._parquet:
            import pyarrow as pa
            import pyarrow.parquet as pq

            pa_types = {"int": pa.int64(), "float": pa.float64(), "string": pa.string(),
                        "bool": pa.bool_()}
            self._schema = pa.schema([(c, pa_types[self._type(c)]) for c in self.columns])
            self._writer = pq.ParquetWriter(str(self.tmp), self._schema)
        else:
            self._fh = open(self.tmp, "w", newline="", encoding="utf-8")  # noqa: SIM115
            self._csv = csv.DictWriter(self._fh, self.columns, extrasaction="ignore")
            self._csv.writeheader()

    def _type(self, c: str) -> str:
        if c in self.types:
            return self.types[c]
        if c in _STRING:
            return "string"
        if c in _INT:
            return "int"
        if c in _BOOL:
            return "bool"
        return "float"

    def write(self, rows: Iterable[Mapping[str, Any]]) -> None:
        self._buf.extend(dict(r) for r in rows)
        if len(self._buf) >= ROW_BATCH:
            self.flush()

    def _cell(self, c: str, v: Any) -> Any:
        if v is None:
            return None
        t = self._type(c)
        if t == "float":
            return float(v)
        if t == "int":
            return int(v)
        if t == "bool":
            return bool(v)
        return v if isinstance(v, str) else json.dumps(v)

    def flush(self) -> None:
        if not self._buf:
            return
        if self._parquet:
            import pyarrow as pa

            cols = {c: [self._cell(c, r.get(c)) for r in self._buf] for c in self.columns}
            self._writer.write_table(pa.Table.from_pydict(cols, schema=self._schema))
        else:
            for r in self._buf:
                self._csv.writerow({c: "" if r.get(c) is None else r.get(c) for c in self.columns})
            self._fh.flush()
        self.rows += len(self._buf)
        self._buf = []

    def close(self) -> None:
        """Write what is buffered and put the table in place."""
        self.flush()
        if self._parquet:
            self._writer.close()
        else:
            self._fh.close()
        os.replace(self.tmp, self.path)


def read_table(path: str | Path, columns: Sequence[str] | None = None) -> dict[str, list[Any]]:
    """A sweep table as ``{column: list of values}`` (None for empty cells)."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        # ParquetFile.read takes column names as they are (read_table reads dots as nesting)
        pf = pq.ParquetFile(str(path))
        return pf.read(columns=list(columns) if columns else None).to_pydict()
    with open(path, newline="", encoding="utf-8") as fh:
        rd = csv.DictReader(fh)
        names = list(columns) if columns else list(rd.fieldnames or [])
        out: dict[str, list[Any]] = {c: [] for c in names}
        for r in rd:
            for c in names:
                out[c].append(_parse_csv(r.get(c, "")))
    return out


def _parse_csv(text: str | None) -> Any:
    if text is None or text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


class SweepDir:
    """A sweep directory (module docstring)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.records = self.root / "records"

    @property
    def meta_path(self) -> Path:
        return self.root / "sweep.json"

    def exists(self) -> bool:
        return self.meta_path.exists()

    def create(self, meta: Mapping[str, Any], points: Iterable[Mapping[str, Any]]) -> None:
        if self.root.exists() and any(self.root.iterdir()) and not self.exists():
            raise SweepError(
                f"{self.root}: not empty and not a sweep directory (no sweep.json); "
                "choose another --out"
            )
        self.records.mkdir(parents=True, exist_ok=True)
        tmp = self.root / "points.jsonl.tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            for i, p in enumerate(points):
                fh.write(json.dumps({"point": i, **p}) + "\n")
        os.replace(tmp, self.root / "points.jsonl")
        _write_json(self.meta_path, meta)

    def meta(self) -> dict[str, Any]:
        try:
            return json.loads(self.meta_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise SweepError(f"{self.meta_path}: cannot read: {exc}") from None

    def points(self) -> Iterator[dict[str, Any]]:
        path = self.root / "points.jsonl"
        try:
            with open(path, encoding="utf-8") as fh:
                for n, line in enumerate(fh, 1):
                    if line.strip():
                        try:
                            yield json.loads(line)
                        except ValueError as exc:
                            raise SweepError(f"{path}:{n}: damaged: {exc}") from None
        except UnicodeDecodeError as exc:
            raise SweepError(f"{path}: damaged: not UTF-8 text ({exc.reason})") from None

    def done(self) -> set[int]:
        """Ids of the points with a record."""
        if not self.records.is_dir():
            return set()
        return {int(p.stem) for p in self.records.glob("*.json") if p.stem.isdigit()}

    def record_path(self, point: int) -> Path:
        return self.records / f"{point:06d}.json"

    def write_record(self, rec: Mapping[str, Any]) -> None:
        _write_json(self.record_path(int(rec["point"])), rec)

    def read_record(self, point: int) -> dict[str, Any]:
        path = self.record_path(point)
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except ValueError as exc:  # JSON and UTF-8 errors
            raise SweepError(f"{path}: damaged: {exc}") from None

    def iter_records(self) -> Iterator[dict[str, Any]]:
        """Every kept record, in point order, one at a time."""
        for i in sorted(self.done()):
            yield self.read_record(i)

    def table_path(self, name: str, fmt: str) -> Path:
        return self.root / f"{name}.{fmt}"

    def find_table(self, name: str) -> Path | None:
        for fmt in ("parquet", "csv"):
            p = self.table_path(name, fmt)
            if p.exists():
                return p
        return None


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=_json_default), encoding="utf-8")
    os.replace(tmp, path)


def _json_default(o: Any) -> Any:
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
    except ImportError:  # pragma: no cover
        pass
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
