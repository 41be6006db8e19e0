"""Heaters-off times measured on the board side (a board process behind a pty, the host
a real `smarig run`), the figures of docs/operating.md section 9:

    .venv/bin/python benchmarks/safety_figures.py [repeats]

For each signal: seconds from the signal to the board's duties all 0 (min/median/max).
"""

from __future__ import annotations

import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "safety"))

from conftest import Board, Host  # noqa: E402

HEAT = ("--set", "controller.heat_start_s=0.3", "--set", "controller.heat_s=5", "--duration", "20")


def once(tmp: Path, sig: int, i: int) -> float:
    b = Board(tmp / f"b{sig}-{i}.jsonl")
    h = Host(b.path, tmp / f"o{sig}-{i}", *HEAT)
    try:
        assert b.wait(b.heating_since, 30), h.stderr()
        time.sleep(1.0)
        t = h.signal(sig)
        h.wait(10)
        b.wait(lambda: b.off_at(t) is not None, 2)
        return b.off_at(t) - t
    finally:
        h.close()
        b.close()


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    with tempfile.TemporaryDirectory() as d:
        for sig in (signal.SIGHUP, signal.SIGQUIT, signal.SIGTERM, signal.SIGINT, signal.SIGKILL):
            xs = [once(Path(d), sig, i) for i in range(n)]
            print(f"{signal.Signals(sig).name}: heaters off after min {min(xs):.3f} s, "
                  f"median {statistics.median(xs):.3f} s, max {max(xs):.3f} s ({n} runs)")
