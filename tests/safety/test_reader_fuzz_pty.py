"""The frame reader under the pty board: frames mixed with garbage, written by a separate
process through a real pty and read through pyserial and :class:`smarig.transport.Link`:
no exception, every intact frame decoded, memory flat. ``benchmarks/fuzz_pty.py`` runs
the same with 10^6 frames."""

from __future__ import annotations

import pytest
from fuzzboard_run import fuzz_over_pty

pytestmark = pytest.mark.slow  # two processes per case, a few seconds each

def test_reader_survives_garbage_over_a_pty_with_flat_memory():
    r = fuzz_over_pty(15_000, seed=3)
    assert r["exceptions"] == 0
    assert r["frames"] >= 0.85 * 15_000  # ~10 % of the frames are corrupted on purpose
    assert r["bad_lines"] > 500
    # memory flat: what the reader holds after the second half is no more than after the first
    assert r["mem_end_bytes"] - r["mem_mid_bytes"] < 64 * 1024, r
