"""Speed of the protocol and of ``sim://``: ``smarig bench sim`` (or ``python -m smarig.sim.bench``).

It prints a JSON object with:

- ``parse_us_median`` / ``parse_us_p99``: :func:`smarig.protocol.parse_line` on a
  two-wire frame, µs per frame;
- ``reader_us_per_frame``: :meth:`FrameReader.feed` fed one frame per call;
- ``sim_frames_per_s``, ``sim_speedup``: a host loop on ``sim://`` (two wires,
  20 Hz) that polls through :class:`smarig.transport.Link`, parses and answers
  ``D`` after every frame; frames per wall second and device seconds per wall
  second;
- ``sim_frame_p99_ms``: 99th percentile of the wall time per frame of that loop
  (emulated firmware and plant included).
"""

from __future__ import annotations

import json
import statistics
import time
from typing import Any

from smarig.protocol import FrameReader, SetDuties, format_frame, parse_line
from smarig.types import Flags, Frame

__all__ = ["measure_parse", "measure_sim_loop"]


def _percentile(values: list[float], q: float) -> float:
    return statistics.quantiles(values, n=100, method="inclusive")[int(q) - 1]


def measure_parse(n: int = 20000) -> dict[str, float]:
    """Parse cost of a two-wire frame line, µs (median and 99th percentile of batches of 100)."""
    lines = [
        format_frame(
            Frame(i, 50 * i, Flags.PULSE, ((1023, 452, 41), (1023, 470, 40)), 310, 86, (255, 0))
        )
        for i in range(n)
    ]
    per_batch = []
    clock = time.perf_counter
    for i in range(0, n, 100):
        batch = lines[i : i + 100]
        t = clock()
        for line in batch:
            parse_line(line)
        per_batch.append((clock() - t) / len(batch) * 1e6)
    reader = FrameReader("smarig")
    t = clock()
    for line in lines:
        reader.feed(line)
    feed_us = (clock() - t) / n * 1e6
    return {
        "parse_us_median": statistics.median(per_batch),
        "parse_us_p99": _percentile(per_batch, 99),
        "reader_us_per_frame": feed_us,
    }


def measure_sim_loop(
    url: str = "sim://?wires=sma1,sma2&seed=1", frames: int = 20000
) -> dict[str, Any]:
    """Frames per wall second of a parse-and-answer host loop on ``url``."""
    from smarig.transport import open_link

    link = open_link(url)
    try:
        if link.hello(2.0) is None:
            raise RuntimeError(f"{url}: no hello")
        clock = time.perf_counter
        per_frame = []
        n = 0
        d0 = link.port.device_time_s
        t0 = last = clock()
        while n < frames:
            for item in link.poll():
                if type(item) is Frame:
                    n += 1
                    link.send(SetDuties((128,) * item.n_wires))
                    now = clock()
                    per_frame.append(now - last)
                    last = now
        wall = clock() - t0
        dev = link.port.device_time_s - d0
    finally:
        link.close()
    return {
        "url": url,
        "frames": n,
        "wall_s": wall,
        "sim_frames_per_s": n / wall,
        "sim_speedup": dev / wall,
        "sim_frame_p99_ms": _percentile(per_frame, 99) * 1e3,
        "bad_lines": link.stats.bad_lines,
    }


if __name__ == "__main__":
    print(json.dumps({**measure_parse(), **measure_sim_loop()}, indent=2))
