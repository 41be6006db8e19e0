"""Host side of the pty fuzz (shared by the test and benchmarks/fuzz_pty.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def fuzz_over_pty(n: int, seed: int = 1) -> dict:
    from smarig.transport import open_link
    from smarig.types import Frame

    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    board = subprocess.Popen([sys.executable, str(Path(__file__).with_name("fuzzboard.py")),
                              str(n), str(seed)], env=env, stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    path = board.stdout.readline().strip()
    link = open_link(path, protocol="smarig", timeout=0.5)
    board.stdin.write("go\n")
    board.stdin.flush()
    frames = exceptions = 0
    mem_mid = None
    # the reader logs each missed frame; a test's log capture keeps every record, which
    # is the harness's memory, not the reader's
    import logging

    plog = logging.getLogger("smarig.protocol")
    old_level = plog.level
    plog.setLevel(logging.ERROR)
    tracemalloc.start()
    t0 = time.perf_counter()
    idle = 0
    try:
        while idle < 4:
            try:
                items = link.poll()
            except Exception:  # noqa: BLE001 - counted: the figure is 0
                exceptions += 1
                continue
            idle = 0 if items else idle + 1
            frames += sum(1 for i in items if isinstance(i, Frame))
            if mem_mid is None and frames >= n // 2:
                mem_mid = tracemalloc.get_traced_memory()[0]
        wall = time.perf_counter() - t0
        mem_end, mem_peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
        plog.setLevel(old_level)
        st = link.stats
        link.close()
        board.stdin.write("done\n")
        board.stdin.flush()
        board.wait(10)
    return {"frames_sent": n, "frames": frames, "exceptions": exceptions,
            "bad_lines": st.bad_lines, "bad_reasons": dict(st.bad_reasons),
            "mem_mid_bytes": mem_mid or 0, "mem_end_bytes": mem_end, "mem_peak_bytes": mem_peak,
            "wall_s": wall}
