"""Live writer of a run directory (docs/architecture.md, "Run directory").

The control loop never touches the disk: :meth:`RunWriter.row` and
:meth:`RunWriter.event` queue lines in memory, and a writer thread appends
them and calls ``os.fsync`` at least once per second of wall time. So a slow
disk cannot starve the loop (the device watchdog would trip), and a
``kill -9`` or a power cut loses at most the last second, while
``frames.csv`` stays a readable CSV.

Each flush writes whole lines. If a write fails (a full disk), the file is cut
back to its last complete row, the error is kept in :attr:`RunWriter.error`
(the runner stops the run) and :meth:`RunWriter.close` still writes the
summary: in the run directory if it fits, else in the temporary directory,
and on stderr, naming the last complete row.

Run directories are claimed atomically: the directory is made with ``mkdir``
(or an existing empty one is used) and ``frames.csv`` is created with
``O_EXCL``, so of two runs started on one ``--out`` exactly one gets it.
"""

from __future__ import annotations

import collections
import datetime as _dt
import errno
import json
import os
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from smarig.errors import SmarigError


class RowHead(NamedTuple):
    """The first columns of a frames.csv row (docs/architecture.md, "Run directory")."""

    t_s: float
    seq: int
    device_ms: int
    flags: int


class WireCells(NamedTuple):
    """One wire's columns of a frames.csv row, named ``<wire>_<field>`` in the header."""

    c1: int
    c2: int
    c3: int
    v1: float
    v2: float
    v3: float
    r_raw_ohm: float
    r_ohm: float
    duty: int
    duty_cmd: int
    volts: float
    state: str
    r_ref_ohm: float | None


class RowTail(NamedTuple):
    """The last columns of a frames.csv row."""

    disp_counts: int
    disp_mm: float
    load_counts: int
    force_n: float
    ref_mm: float | None
    state: str


HEAD: tuple[str, ...] = RowHead._fields
PER_WIRE: tuple[str, ...] = WireCells._fields
TAIL: tuple[str, ...] = RowTail._fields


def frame_columns(wires: Sequence[str], extra: Sequence[str] = ()) -> list[str]:
    """Column names of frames.csv for these wire names, in order (a controller's
    ``extra`` columns, if any, after the standard ones)."""
    cols = list(HEAD)
    for w in wires:
        cols.extend(f"{w}_{c}" for c in PER_WIRE)
    cols.extend(TAIL)
    cols.extend(extra)
    return cols


def frame_row(head: RowHead, wires: Sequence[WireCells], tail: RowTail) -> list[Any]:
    """One frames.csv row in :func:`frame_columns` order, from its named parts.

    The parts are built by field name (``WireCells(c1=..., r_ohm=...)``); their
    field order is the column order, so a row and its header cannot drift apart.
    """
    row: list[Any] = list(head)
    for cells in wires:
        row.extend(cells)
    row.extend(tail)
    return row


def utc_now() -> _dt.datetime:
    return _dt.datetime.now(_dt.timezone.utc)


def new_run_dir(base: str | Path, mode: str, when: _dt.datetime | None = None) -> Path:
    """``base/<UTC timestamp>-<mode>/``, created (atomically, with ``mkdir``) and made
    unique with a suffix ``-2``, ``-3``... when another run took the name, even in
    the same second from another process."""
    when = when or utc_now()
    stamp = when.strftime("%Y%m%dT%H%M%SZ")
    base = Path(base)
    try:
        base.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SmarigError(f"{base}: cannot create the runs directory: {exc.strerror}") from None
    for n in range(1, 10000):
        path = base / (f"{stamp}-{mode}" if n == 1 else f"{stamp}-{mode}-{n}")
        try:
            path.mkdir()
        except FileExistsError:
            continue
        except OSError as exc:
            raise SmarigError(f"{path}: cannot create the run directory: {exc.strerror}") from None
        return path
    raise SmarigError(f"{base}: no free run directory name for {stamp}-{mode}")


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


def csv_line(values: Sequence[Any]) -> str:
    """One frames.csv line (with its newline) as :meth:`RunWriter.row` writes it: floats
    to 6 significant digits, None and nan as empty cells."""
    return ",".join(map(_fmt, values)) + "\n"


class RunWriter:
    """Writes frames.csv, events.csv, run.yaml and summary.json of one run.

    Parameters
    ----------
    path : Path
        Run directory (created, or an existing empty directory; claimed atomically).
    wires : sequence of str
        Wire names (column prefixes).
    flush_s : float, s
        Longest wall time between two flushes to disk.
    extra : sequence of str
        A controller's own columns, after the standard ones (:func:`frame_columns`).

    Attributes
    ----------
    rows : int
        Rows queued.
    rows_written : int
        Rows on disk (complete, flushed).
    error : str or None
        Why the record could not be written (e.g. the disk is full).
    """

    def __init__(self, path: str | Path, wires: Sequence[str], flush_s: float = 1.0,
                 extra: Sequence[str] = ()) -> None:
        self.path = Path(path)
        check_run_dir(self.path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SmarigError(f"{self.path}: cannot create the run directory: {exc.strerror}") from None
        self.columns = frame_columns(wires, extra)
        self.flush_s = flush_s
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
        try:
            self._fd = os.open(self.path / "frames.csv", flags, 0o644)
        except FileExistsError:
            raise SmarigError(
                f"{self.path}: another run claimed this directory at the same moment; a run "
                "never overwrites recorded data: choose another --out"
            ) from None
        except OSError as exc:
            raise SmarigError(f"{self.path}: cannot create frames.csv: {exc.strerror}") from None
        self._evfd = os.open(self.path / "events.csv", flags, 0o644)
        self._q: collections.deque[str] = collections.deque()
        self._evq: collections.deque[str] = collections.deque()
        self._q.append(",".join(self.columns) + "\n")
        self._evq.append("t_s,wire,kind,detail\n")
        self._off = [0, 0]
        self.rows = 0
        self.rows_written = 0
        self.last_row = ""
        self.error: str | None = None
        self.sync_s: list[float] = []  # wall time of each flush + fsync (for diagnostics)
        self._wake = threading.Event()
        self._done = False
        self._lock = threading.Lock()  # one flush at a time (thread or close)
        self._flush()
        self._thread = threading.Thread(target=self._run, name="smarig-writer", daemon=True)
        self._thread.start()

    def write_meta(self, meta: dict[str, Any]) -> None:
        """run.yaml: the recipe as run and where it ran."""
        try:
            _dump_yaml(self.path / "run.yaml", meta)
        except OSError as exc:
            self._fail(f"run.yaml: {exc.strerror or exc}")

    def row(self, values: Sequence[Any]) -> None:
        """Queue one frame row (values in :attr:`columns` order); never blocks on the disk."""
        self._q.append(csv_line(values))
        self.rows += 1

    def event(self, t_s: float, wire: str, kind: str, detail: str = "") -> None:
        """Queue a controller or runner event (heat_on, interlock, watchdog, safe_stop...)."""
        detail = detail.replace(",", ";").replace("\n", " ")
        self._evq.append(f"{t_s:.3f},{wire},{kind},{detail}\n")

    def sync(self) -> None:
        """Write and fsync what is queued now, in the caller's thread (the runner calls
        it after the safe stop, so :attr:`error` is final before the summary)."""
        self._flush()

    # ------------------------------------------------------------ writer thread

    def _run(self) -> None:
        while not self._done:
            self._wake.wait(self.flush_s)
            self._wake.clear()
            if self._done:
                return
            self._flush()

    def _fail(self, why: str) -> None:
        if self.error is None:
            self.error = why

    def _drain(self, q: collections.deque[str]) -> tuple[bytes, int, str]:
        lines = []
        while q:
            lines.append(q.popleft())
        return "".join(lines).encode("utf-8"), len(lines), (lines[-1] if lines else "")

    def _flush(self) -> None:
        with self._lock:
            t0 = time.monotonic()
            for i, (fd, q) in enumerate(((self._fd, self._q), (self._evfd, self._evq))):
                if self.error is not None and i == 0:
                    q.clear()  # the record is already cut at its last complete row
                    continue
                first = self._off[i] == 0
                data, _, _ = self._drain(q)
                if not data:
                    continue
                kept = self._write_all(i, fd, data)
                if i == 0 and kept:
                    part = data[:kept]
                    self.rows_written += part.count(b"\n") - (1 if first else 0)
                    tail = part[:-1].rsplit(b"\n", 1)[-1].decode("utf-8")
                    if not (first and part.count(b"\n") == 1):
                        self.last_row = tail
            for fd in (self._fd, self._evfd):
                try:
                    os.fsync(fd)
                except OSError as exc:
                    if exc.errno not in (errno.EINVAL, errno.EROFS):  # a pipe, a special fs
                        self._fail(f"fsync: {exc.strerror}")
            self.sync_s.append(time.monotonic() - t0)

    def _write_all(self, i: int, fd: int, data: bytes) -> int:
        """Append ``data`` (whole lines); returns how many bytes of it are on file. On a
        failure the file is cut back to the last complete line that fitted."""
        start = self._off[i]
        done = 0
        try:
            while done < len(data):
                done += os.write(fd, data[done:])
        except OSError as exc:
            cut = data.rfind(b"\n", 0, done) + 1
            name = "frames.csv" if i == 0 else "events.csv"
            rows = self.rows_written + (
                data[:cut].count(b"\n") - (1 if start == 0 and cut else 0) if i == 0 else 0)
            self._fail(f"{name}: {exc.strerror or exc} after row {rows}")
            try:
                os.ftruncate(fd, start + cut)
                os.lseek(fd, start + cut, os.SEEK_SET)
            except OSError:
                pass
            self._off[i] = start + cut
            return cut
        self._off[i] = start + len(data)
        return len(data)

    # ------------------------------------------------------------ close

    def close(self, summary: dict[str, Any]) -> dict[str, Any]:
        """Flush everything, close the files and write summary.json (never raises).

        The summary gains ``record``: rows queued and written, the last complete
        row's time, and the error if the record is incomplete. Returns it.
        """
        if not self._done:
            self._done = True
            self._wake.set()
            self._thread.join(timeout=10.0)
            self._flush()
            for fd in (self._fd, self._evfd):
                try:
                    os.close(fd)
                except OSError:
                    pass
        last_t = self.last_row.split(",", 1)[0] if self.last_row else ""
        summary = dict(summary)
        summary["record"] = {
            "rows": self.rows,
            "rows_written": self.rows_written,
            "last_complete_row_t_s": float(last_t) if last_t else None,
            "complete": self.error is None and self.rows_written == self.rows,
            "error": self.error,
        }
        if self.error is not None:
            where = self.write_summary_anywhere(summary)
            print(f"error: the record of {self.path} is incomplete: {self.error}; frames.csv "
                  f"ends at its last complete row ({self.rows_written} rows, t_s {last_t or '-'}); "
                  f"summary {where}:\n{json.dumps(summary, default=str)}", file=sys.stderr)
        else:
            self.write_summary_anywhere(summary)
        return summary

    def write_summary_anywhere(self, summary: dict[str, Any]) -> str:
        """summary.json in the run directory, else in the temporary directory; where it went."""
        try:
            _dump_json(self.path / "summary.json", summary)
            return f"written to {self.path / 'summary.json'}"
        except OSError as exc:
            self._fail(f"summary.json: {exc.strerror or exc}")
        try:
            fd, name = tempfile.mkstemp(prefix=f"smarig-summary-{self.path.name}-", suffix=".json")
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(json.dumps(summary, indent=2, default=str) + "\n")
            return f"written to {name} (no room in the run directory)"
        except OSError:
            return "not written anywhere (no room on disk): here it is"
