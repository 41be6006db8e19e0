"""Hot-path cost: the host must parse a frame in a few µs (budget: 1 ms per frame in all)."""

from __future__ import annotations

import statistics
import time

from smarig.protocol import FrameReader, format_frame, parse_line
from smarig.types import Flags, Frame


def test_parse_and_feed_cost_per_frame() -> None:
    lines = [
        format_frame(
            Frame(i, 50 * i, Flags.PULSE, ((1023, 452, 41), (1023, 470, 40)), 310, 86, (255, 0))
        )
        for i in range(3000)
    ]
    reader = FrameReader("smarig")
    parse_us, feed_us = [], []
    for i in range(0, 3000, 100):
        batch = lines[i : i + 100]
        t = time.perf_counter()
        for line in batch:
            parse_line(line)
        parse_us.append((time.perf_counter() - t) * 1e4)
        t = time.perf_counter()
        for line in batch:
            reader.feed(line)
        feed_us.append((time.perf_counter() - t) * 1e4)
    assert reader.stats.frames == 3000
    # ~5 µs and ~7 µs on an idle core; 10x headroom for a loaded shared machine
    assert statistics.median(parse_us) < 50.0
    assert statistics.median(feed_us) < 70.0
