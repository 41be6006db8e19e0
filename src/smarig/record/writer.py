"""Live writer of a run directory (docs/architecture.md, "Run directory").

Rows reach the operating system at least once per second of wall time
(``flush`` + ``os.fsync``), so a ``kill -9`` or a power cut loses at most the
last second and ``frames.csv`` stays a readable CSV (at worst a last,
partial row, which the reader drops).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from smarig.errors import SmarigError

PER_WIRE = (
    "c1", "c2", "c3", "v1", "v2", "v3", "r_raw_ohm", "r_ohm",
    "duty", "duty_cmd", "volts", "state", "r_ref_ohm",
)  # fmt: skip
HEAD = ("t_s", "seq", "device_ms", "flags")
TAIL = ("disp_counts", "disp_mm", "load_counts", "force_n", "ref_mm", "state")


def frame_columns(wires: Sequence[str]) -> list[str]:
    """Column names of frames.csv for these wire names, in order."""
    cols = list(HEAD)
    for w in wires:
        cols.extend(f"{w}_{c}" for c in PER_WIRE)
    cols.extend(TAIL)
    return cols


def utc_now() -> _dt.datetime:
    return _dt.datetime.now(_dt.timezone.utc)


def new_run_dir(base: str | Path, mode: str, when: _dt.datetime | None = None) -> Path:
    """``base/<UTC timestamp>-<mode>/``, made unique with a suffix if it exists."""
    when = when or utc_now()
    stamp = when.strftime("%Y%m%dT%H%M%SZ")
    base = Path(base)
    path = base / f"{stamp}-{mode}"
    n = 1
    while path.exists():
        n += 1
        path = base / f"{stamp}-{mode}-{n}"
    return path


def check_run_dir(path: str | Path) -> None:
    """Refuse a run directory that would overwrite recorded data (or is not a directory)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise SmarigError(f"{path}: exists and is not a directory; choose another --out")
    if path.is_dir() and any(path.iterdir()):
        raise SmarigError(
            f"{path}: directory is not empty; a run never overwrites recorded data: "
            "choose another --out (or leave it out for runs/<timestamp>-<mode>/)"
        )


def _dump_yaml(path: Path, data: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True), encoding="utf-8")
    os.replace(tmp, path)


def _dump_json(path: Path, data: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if v != v:  # nan
            return ""
        return f"{v:.6g}"
    return str(v)


class RunWriter:
    """Writes frames.csv, events.csv, run.yaml and summary.json of one run.

    Parameters
    ----------
    path : Path
        Run directory (created).
    wires : sequence of str
        Wire names (column prefixes).
    flush_s : float, s
        Longest wall time between two flushes to disk.
    """

    def __init__(self, path: str | Path, wires: Sequence[str], flush_s: float = 1.0) -> None:
        self.path = Path(path)
        check_run_dir(self.path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SmarigError(f"{self.path}: cannot create the run directory: {exc.strerror}") from None
        self.columns = frame_columns(wires)
        self.flush_s = flush_s
        self._f = open(self.path / "frames.csv", "w", encoding="utf-8", newline="")  # noqa: SIM115
        self._f.write(",".join(self.columns) + "\n")
        self._ev = open(self.path / "events.csv", "w", encoding="utf-8", newline="")  # noqa: SIM115
        self._ev.write("t_s,wire,kind,detail\n")
        self._sync()
        self._last_flush = time.monotonic()
        self.rows = 0

    def write_meta(self, meta: dict[str, Any]) -> None:
        """run.yaml: the recipe as run and where it ran."""
        _dump_yaml(self.path / "run.yaml", meta)

    def row(self, values: Sequence[Any]) -> None:
        """Append one frame row (values in :attr:`columns` order)."""
        self._f.write(",".join(map(_fmt, values)) + "\n")
        self.rows += 1
        now = time.monotonic()
        if now - self._last_flush >= self.flush_s:
            self._sync()
            self._last_flush = now

    def event(self, t_s: float, wire: str, kind: str, detail: str = "") -> None:
        """Append a controller event (heat_on, heat_off, release, hold, interlock...)."""
        detail = detail.replace(",", ";").replace("\n", " ")
        self._ev.write(f"{t_s:.3f},{wire},{kind},{detail}\n")

    def _sync(self) -> None:
        for f in (self._f, self._ev):
            f.flush()
            try:
                os.fsync(f.fileno())
            except OSError:  # pragma: no cover - e.g. a pipe or a special file system
                pass

    def close(self, summary: dict[str, Any]) -> None:
        """Flush everything and write summary.json."""
        if not self._f.closed:
            self._sync()
            self._f.close()
            self._ev.close()
        _dump_json(self.path / "summary.json", summary)
