"""Fault injection: the board in its own process behind a pty (board.py), the host as a
real ``smarig run`` subprocess. Times on both sides are ``time.monotonic`` (one clock
for every process of the machine)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _shared import BINARY, ROOT, src_env

BOARD = str(Path(__file__).with_name("board.py"))


class Board:
    """``board.py`` as a subprocess (see its docstring)."""

    def __init__(self, log: Path, *args: str) -> None:
        self.log = log
        self.proc = subprocess.Popen([sys.executable, BOARD, str(log), *args], env=src_env(),
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.path = self.proc.stdout.readline().strip()
        assert self.path.startswith("/dev/"), self.path

    def fault(self, what: str) -> float:
        t = time.monotonic()
        self.proc.stdin.write(what + "\n")
        self.proc.stdin.flush()
        return t

    def events(self, kind: str | None = None) -> list[dict]:
        out = []
        for line in self.log.read_text().splitlines():
            try:
                e = json.loads(line)
            except ValueError:
                continue  # a line being written
            if kind is None or e["kind"] == kind:
                out.append(e)
        return out

    def heating_since(self, t: float = 0.0) -> bool:
        return any(any(e["duties"]) for e in self.events("duties") if e["t"] >= t)

    def off_at(self, after: float) -> float | None:
        """Board time at which every duty was 0 and stayed 0, for the state at ``after``
        (``after`` itself when already off)."""
        state_on, t_off = False, None
        for e in self.events("duties"):
            if e["t"] <= after:
                state_on = any(e["duties"])
                continue
            if any(e["duties"]):
                t_off = None
                state_on = True
            elif t_off is None:
                t_off = e["t"]
        if not state_on and t_off is None:
            return after
        return t_off

    def peak_c(self) -> float:
        return max(max(e["c"]) for e in self.events("temp"))

    def wait(self, pred, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.02)
        return False

    def close(self) -> None:
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=3)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


class Host:
    """``smarig run binary --port BOARD ...`` as a subprocess, in its own session."""

    def __init__(self, port: str, out: Path, *extra: str, recipe: str = BINARY,
                 mode: str = "binary") -> None:
        self.out = out
        self.err_path = out.parent / f"{out.name}.stderr"
        self._err = open(self.err_path, "w")  # noqa: SIM115
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "smarig", "run", mode, "--port", port, "--recipe", recipe,
             "--out", str(out), "--plain", *extra],
            env=src_env(), cwd=ROOT, stdout=subprocess.PIPE, stderr=self._err, text=True,
            start_new_session=True,
        )

    def signal(self, sig: int) -> float:
        t = time.monotonic()
        self.proc.send_signal(sig)
        return t

    def wait(self, timeout_s: float) -> tuple[int, float]:
        """Exit code and when it exited (monotonic); kills it (and fails) after ``timeout_s``."""
        try:
            rc = self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f"the host hung past {timeout_s} s; stderr:\n{self.stderr()}") from None
        return rc, time.monotonic()

    def stderr(self) -> str:
        self._err.flush()
        return self.err_path.read_text()

    def summary(self) -> dict:
        return json.loads((self.out / "summary.json").read_text())

    def events(self) -> list[dict]:
        from smarig.record import read_run

        return read_run(self.out).events

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self._err.close()
        if self.proc.stdout:
            self.proc.stdout.close()


@pytest.fixture
def rig(tmp_path):
    """``rig(*board_args)`` -> Board; ``host(board, name, *extra)`` via ``rig.host``."""
    made: list = []

    class Rig:
        def board(self, *args: str) -> Board:
            b = Board(tmp_path / f"board{len(made)}.jsonl", *args)
            made.append(b)
            return b

        def host(self, board: Board, name: str, *extra: str, **kw) -> Host:
            h = Host(board.path, tmp_path / name, *extra, **kw)
            made.append(h)
            return h

    yield Rig()
    for m in reversed(made):
        m.close()


__all__ = ["Board", "Host", "signal"]
