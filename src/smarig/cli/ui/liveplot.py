"""Live plot of a running experiment: displacement and resistances over a moving window.

The control loop never waits for drawing. :class:`LivePlot` is a runner
observer: its :meth:`~LivePlot.on_frame` appends one tuple to a list; about ten
times a second it thins the list to at most ``max_rows`` rows and writes them,
as one JSON line, to a pipe into a separate drawing process
(``python -m smarig.cli.ui.liveplot``) through a non-blocking write. When the drawing
process falls behind and the pipe is full, new rows are dropped (counted in
:attr:`LivePlot.dropped`), never waited for.

The drawing process owns matplotlib. With an interactive backend it opens a
window, redrawn ``fps`` times a second; the window stays open after the run
until it is closed. With a non-interactive backend (``MPLBACKEND=Agg``, no
display) or ``png=`` it renders to a PNG file about once a second (written to a
temporary file and renamed, so a viewer never sees half a file) and a last time
when the run ends.

Pipe format, one JSON object per line:
``{"wires": [...], "mode": ..., "run_dir": ...}`` first, then
``{"rows": [[t_s, disp_mm, ref_mm, r_1.., r_ref_1..], ...]}``, then
``{"end": status, "reason": ...}`` (NaN stands for "none").
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import select
import subprocess
import sys
import tempfile
import time
from collections import deque
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

__all__ = ["LivePlot", "interactive_display", "main"]

_NON_INTERACTIVE = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}
_NAN = float("nan")


def interactive_display() -> bool:
    """Whether a plot window can probably open (``MPLBACKEND`` or, on Linux, a display)."""
    backend = os.environ.get("MPLBACKEND", "").strip().lower()
    if backend:
        return backend not in _NON_INTERACTIVE
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


class LivePlot:
    """Runner observer feeding a drawing process (see the module docstring).

    Parameters
    ----------
    png : str, Path or None
        Render to this PNG file instead of a window (non-interactive backend).
    fallback_png : str, Path or None
        Where to render when no window can open; default ``<run_dir>/liveplot.png``.
    window_s : float, s
        Width of the moving window, device time.
    send_every_s : float, s
        How often rows go to the drawing process (wall clock).
    max_rows : int
        At most this many rows per send (older rows of a send are thinned).
    max_pending : int, bytes
        Bytes kept while the pipe is full; beyond that new rows are dropped.
    command : list of str or None
        The drawing process (default ``[sys.executable, "-m", "smarig.cli.ui.liveplot"]``);
        its options are appended.
    end_wait_s : float, s
        After the run, how long to wait for the last PNG (file mode only).
    """

    def __init__(self, png: str | Path | None = None, fallback_png: str | Path | None = None,
                 window_s: float = 30.0, send_every_s: float = 0.1, max_rows: int = 400,
                 max_pending: int = 1 << 20, command: list[str] | None = None,
                 end_wait_s: float = 10.0) -> None:
        self.png = Path(png) if png else None
        self.fallback_png = Path(fallback_png) if fallback_png else None
        self.window_s = window_s
        self.send_every_s = send_every_s
        self.max_rows = max_rows
        self.max_pending = max_pending
        self.command = command or [sys.executable, "-m", "smarig.cli.ui.liveplot"]
        self.end_wait_s = end_wait_s
        self.proc: subprocess.Popen[bytes] | None = None
        self.target = ""  # "window" or the PNG path, for the CLI to tell the operator
        self.dropped = 0
        self.sent_rows = 0
        self._rows: list[tuple[float, ...]] = []
        self._pending = b""
        self._fd = -1
        self._next_send = 0.0
        self._dead = False
        self._stderr: Any = None

    # ------------------------------------------------------------ callbacks

    def on_start(self, info: dict[str, Any]) -> None:
        png = self.png
        fallback = self.fallback_png or Path(info["run_dir"]) / "liveplot.png"
        if png is None and not interactive_display():
            png = fallback
        self.target = str(png) if png else "window"
        argv = [*self.command, "--window-s", f"{self.window_s:g}",
                "--fallback-png", str(fallback)]
        if png:
            argv += ["--png", str(png)]
        env = dict(os.environ)
        pkg_root = str(Path(__file__).resolve().parents[1])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (pkg_root, env.get("PYTHONPATH")) if p)
        if png:
            env["MPLBACKEND"] = "Agg"
        # own session: the terminal's Ctrl-C reaches the run, not the plot; a window
        # outlives the run until the operator closes it
        # its stderr goes to a file, not over the status panel; errors are logged from it
        self._stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                     stderr=self._stderr, env=env, start_new_session=True)
        assert self.proc.stdin is not None
        self._fd = self.proc.stdin.fileno()
        os.set_blocking(self._fd, False)  # never wait on the pipe (see _write_line)
        self._write_line({"wires": list(info.get("wires", [])), "mode": info.get("mode", ""),
                          "run_dir": str(info.get("run_dir", ""))}, wait_s=2.0)
        log.info("live plot: %s (pid %d)", self.target, self.proc.pid)

    def on_frame(self, snap: Any) -> None:
        refs = snap.r_ref_ohm or (None,) * len(snap.r_ohm)
        self._rows.append((
            snap.t_s, snap.disp_mm, _NAN if snap.ref_mm is None else snap.ref_mm,
            *snap.r_ohm, *(_NAN if r is None else r for r in refs),
        ))
        now = time.monotonic()
        if now >= self._next_send:
            self._next_send = now + self.send_every_s
            self._send_rows()

    def on_end(self, summary: dict[str, Any]) -> None:
        if self.proc is None:
            return
        self._send_rows()
        self._write_line({"end": summary.get("status", ""), "reason": summary.get("reason", "")},
                         wait_s=2.0)
        try:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
        except OSError:
            pass
        if self.target != "window" and not self._pending:
            try:
                self.proc.wait(timeout=self.end_wait_s)  # the last PNG is drawn after the run
            except subprocess.TimeoutExpired:
                log.warning("live plot process %d still drawing; left running", self.proc.pid)
        if self.dropped:
            log.info("live plot: %d rows dropped (drawing fell behind)", self.dropped)
        err = self.child_errors()
        if err:
            log.warning("live plot process: %s", err)

    def child_errors(self, max_chars: int = 2000) -> str:
        """The drawing process's stderr so far (its last ``max_chars``), stripped."""
        f = self._stderr
        if f is None:
            return ""
        try:
            f.flush()
            size = f.seek(0, os.SEEK_END)
            f.seek(max(0, size - max_chars))
            return f.read().decode("utf-8", "replace").strip()
        except (OSError, ValueError):
            return ""

    def close(self) -> None:
        """End of input for the drawing process if :meth:`on_end` never came; idempotent."""
        proc = self.proc
        if proc is not None and proc.stdin is not None and not proc.stdin.closed:
            try:
                proc.stdin.close()
            except OSError:
                pass

    # ------------------------------------------------------------ plumbing

    def _send_rows(self) -> None:
        rows, self._rows = self._rows, []
        if not rows or self._dead:
            return
        if len(rows) > self.max_rows:
            step = math.ceil(len(rows) / self.max_rows)
            rows = rows[-1::-step][::-1]  # keep the newest row
        if len(self._pending) > self.max_pending:
            self.dropped += len(rows)
            self._flush()
            return
        self.sent_rows += len(rows)
        self._write_line({"rows": rows})

    def _write_line(self, obj: dict[str, Any], wait_s: float = 0.0) -> None:
        """Queue one JSON line and write what the pipe takes now; with ``wait_s``, keep
        trying that long (outside the loop only: start and end of the run), never more."""
        if self._dead:
            return
        self._pending += json.dumps(obj, separators=(",", ":")).encode() + b"\n"
        self._flush()
        end = time.monotonic() + wait_s
        while self._pending and not self._dead:
            left = end - time.monotonic()
            if left <= 0:
                log.info("live plot: drawing process not reading; %d bytes not sent",
                         len(self._pending))
                return
            select.select([], [self._fd], [], left)
            self._flush()

    def _flush(self) -> None:
        while self._pending and not self._dead:
            try:
                n = os.write(self._fd, self._pending)
            except BlockingIOError:
                return
            except (BrokenPipeError, OSError) as exc:
                self._dead = True
                self._pending = b""
                log.warning("live plot closed (%s); the run goes on. %s", exc,
                            self.child_errors(500))
                return
            self._pending = self._pending[n:]


# ====================================================================== drawing process


def _reader(stream: Any, inbox: deque, done: list[dict[str, Any]]) -> None:
    for line in stream:
        try:
            inbox.append(json.loads(line))
        except ValueError:
            continue
    done.append({})


class _Figure:
    """The two axes (displacement, resistances) and their lines."""

    def __init__(self, plt: Any, header: dict[str, Any], window_s: float) -> None:
        self.plt = plt
        self.wires = list(header.get("wires", []))
        self.window_s = window_s
        self.rows: deque[list[float]] = deque()
        self.fig, (self.ax_d, self.ax_r) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
        self.title = f"smarig run {header.get('mode', '')}: {header.get('run_dir', '')}"
        self.fig.suptitle(self.title)
        self.l_disp, = self.ax_d.plot([], [], label="displacement")
        self.l_ref, = self.ax_d.plot([], [], "--", label="reference")
        self.ax_d.set_ylabel("displacement (mm)")
        self.l_r = [self.ax_r.plot([], [], label=w)[0] for w in self.wires]
        self.l_rr = [self.ax_r.plot([], [], "--", color=ln.get_color(), label=f"{w} ref")[0]
                     for w, ln in zip(self.wires, self.l_r, strict=True)]
        self.ax_r.set_ylabel("resistance (ohm)")
        self.ax_r.set_xlabel("device time (s)")
        for ax in (self.ax_d, self.ax_r):
            ax.grid(True, alpha=0.3)

    def add(self, rows: list[list[float]]) -> None:
        self.rows.extend(rows)
        if self.rows:
            t_min = self.rows[-1][0] - self.window_s
            while self.rows and self.rows[0][0] < t_min:
                self.rows.popleft()

    def update(self) -> None:
        if not self.rows:
            return
        cols = list(zip(*self.rows, strict=True))
        t = cols[0]
        n = len(self.wires)
        self.l_disp.set_data(t, cols[1])
        self.l_ref.set_data(t, cols[2])
        for k in range(n):
            self.l_r[k].set_data(t, cols[3 + k])
            self.l_rr[k].set_data(t, cols[3 + n + k])
        t1 = t[-1]
        self.ax_r.set_xlim(max(0.0, t1 - self.window_s), max(t1, self.window_s))
        for line, col in [(self.l_ref, cols[2]), *zip(self.l_rr, cols[3 + n:], strict=True)]:
            line.set_visible(any(math.isfinite(v) for v in col))
        for ax in (self.ax_d, self.ax_r):
            ax.relim(visible_only=True)
            ax.autoscale_view(scalex=False)
            ax.legend(handles=[ln for ln in ax.get_lines() if ln.get_visible()],
                      loc="upper left", fontsize="small")

    def finish(self, end: dict[str, Any]) -> None:
        self.fig.suptitle(f"{self.title}\n{end.get('end', '')}: {end.get('reason', '')}")


def _save(fig: Any, png: Path) -> None:
    png.parent.mkdir(parents=True, exist_ok=True)
    tmp = png.with_name(png.name + ".tmp.png")
    fig.savefig(tmp, dpi=80)
    os.replace(tmp, png)


def main(argv: list[str] | None = None) -> int:
    """The drawing process: ``python -m smarig.cli.ui.liveplot [--png FILE] < pipe``."""
    import signal
    import threading

    ap = argparse.ArgumentParser(prog="python -m smarig.cli.ui.liveplot")
    ap.add_argument("--png", help="render to this file (non-interactive backend)")
    ap.add_argument("--fallback-png", help="render here when no window can open")
    ap.add_argument("--window-s", type=float, default=30.0)
    ap.add_argument("--fps", type=float, default=8.0, help="window redraws per second")
    ap.add_argument("--png-every-s", type=float, default=1.0)
    a = ap.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        os.nice(10)  # drawing yields the CPU to the control loop
    except (AttributeError, OSError):
        pass

    import matplotlib

    if a.png:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    interactive = matplotlib.get_backend().lower() not in _NON_INTERACTIVE and not a.png
    png = Path(a.png or a.fallback_png or "liveplot.png")
    if interactive:
        plt.ion()
    inbox: deque[dict[str, Any]] = deque()
    done: list[dict[str, Any]] = []
    threading.Thread(target=_reader, args=(sys.stdin.buffer, inbox, done), daemon=True).start()
    header: dict[str, Any] | None = None
    fig: _Figure | None = None
    end: dict[str, Any] = {}
    next_png = 0.0
    dirty = False
    while True:
        fresh: list[list[float]] = []
        while inbox:
            msg = inbox.popleft()
            if "wires" in msg and header is None:
                header = msg
                fig = _Figure(plt, header, a.window_s)
            elif "rows" in msg:
                fresh.extend(msg["rows"])
            elif "end" in msg:
                end = msg
        if fig is not None and fresh:
            fig.add(fresh)
            dirty = True
        finished = bool(done) and not inbox
        if fig is not None:
            if finished:
                fig.update()
                fig.finish(end)
                if interactive:
                    plt.ioff()
                    plt.show()
                else:
                    _save(fig.fig, png)
                return 0
            if interactive:
                if dirty:
                    fig.update()
                    fig.fig.canvas.draw_idle()
                    dirty = False
                if not plt.fignum_exists(fig.fig.number):
                    return 0  # the operator closed the window
                plt.pause(1.0 / a.fps)
                continue
            now = time.monotonic()
            if dirty and now >= next_png:
                fig.update()
                _save(fig.fig, png)
                dirty = False
                next_png = time.monotonic() + a.png_every_s
        elif finished:
            return 0
        time.sleep(1.0 / a.fps)


if __name__ == "__main__":
    sys.exit(main())
