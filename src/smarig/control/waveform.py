"""Piecewise-linear waveforms built from recipe segments (volts or mm).

A waveform is a sorted list of breakpoints ``(t, value)``; between them the
value is linear, a repeated time is a jump (steps, square waves). Segments
follow each other: each starts where the previous one ended, in time and in
value. Evaluation is a bisection, O(log n) per sample.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Waveform:
    """Breakpoints ``times`` (s, non-decreasing) and ``values``; held at both ends."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __call__(self, t: float) -> float:
        times, values = self.times, self.values
        if t <= times[0]:
            return values[0]
        if t >= times[-1]:
            return values[-1]
        i = bisect.bisect_right(times, t)
        t0, t1 = times[i - 1], times[i]
        v0, v1 = values[i - 1], values[i]
        if t1 == t0:
            return v1
        return v0 + (v1 - v0) * (t - t0) / (t1 - t0)

    def slope(self, t: float) -> float:
        """Slope of the segment in effect at ``t`` (value per s; 0 outside and on holds;
        a jump has no slope: the segment after it counts)."""
        times, values = self.times, self.values
        if t < times[0] or t >= times[-1]:
            return 0.0
        i = bisect.bisect_right(times, t)
        t0, t1 = times[i - 1], times[i]
        if t1 <= t0:
            return 0.0
        return (values[i] - values[i - 1]) / (t1 - t0)

    def ramp_change(self, t0: float, t1: float) -> float:
        """Change of the value from ``t0`` to ``t1`` along its sloped pieces only (the
        jumps left out): what a preview that does not anticipate steps sees."""
        times, values = self.times, self.values
        if t1 <= t0:
            return 0.0
        total = 0.0
        i = max(1, bisect.bisect_right(times, t0))
        while i < len(times) and times[i - 1] < t1:
            a, b = times[i - 1], times[i]
            if b > a:
                lo, hi = max(a, t0), min(b, t1)
                if hi > lo:
                    total += (values[i] - values[i - 1]) * (hi - lo) / (b - a)
            i += 1
        return total

    @property
    def end_s(self) -> float:
        return self.times[-1]


class _Builder:
    def __init__(self, t0: float, v0: float) -> None:
        self.t = [t0]
        self.v = [v0]

    @property
    def now(self) -> tuple[float, float]:
        return self.t[-1], self.v[-1]

    def jump(self, value: float) -> None:
        t, _ = self.now
        self.t.append(t)
        self.v.append(value)

    def line(self, value: float, duration_s: float) -> None:
        t, _ = self.now
        self.t.append(t + duration_s)
        self.v.append(value)


def build(segments: Iterable[dict], start_s: float = 0.0, initial: float = 0.0) -> Waveform:
    """Build a waveform from segment dicts (already validated by the recipe).

    Segment kinds (``kind`` key), values in the waveform's unit (V or mm):

    - ``hold``: ``value``, ``duration_s`` — jump to value and hold.
    - ``ramp``: ``to``, and ``duration_s`` or ``slope_per_s`` — line from the
      current value.
    - ``triangles``: ``peaks`` (list), ``trough`` (default 0), ``slope_per_s``
      — for each peak: line up to it and back down to the trough at the slope.
    - ``square``: ``high``, ``low``, ``period_s``, ``cycles``, ``duty``
      (fraction high, default 0.5) — jumps between the levels.
    - ``sine``: ``offset``, ``amplitude``, ``period_s``, ``cycles``,
      ``points_per_period`` (default 40) — sampled as a polyline.
    - ``table``: ``times_s`` (relative to the segment start) and ``values``.
    """
    import math

    b = _Builder(start_s, initial)
    for seg in segments:
        kind = seg["kind"]
        if kind == "hold":
            b.jump(seg["value"])
            b.line(seg["value"], seg["duration_s"])
        elif kind == "ramp":
            _, v = b.now
            if seg.get("duration_s") is not None:
                dur = seg["duration_s"]
            else:
                dur = abs(seg["to"] - v) / seg["slope_per_s"]
            b.line(seg["to"], dur)
        elif kind == "triangles":
            slope = seg["slope_per_s"]
            trough = seg.get("trough", 0.0)
            for peak in seg["peaks"]:
                _, v = b.now
                b.line(peak, abs(peak - v) / slope)
                b.line(trough, abs(peak - trough) / slope)
        elif kind == "square":
            high_s = seg["period_s"] * seg.get("duty", 0.5)
            low_s = seg["period_s"] - high_s
            for _ in range(seg["cycles"]):
                b.jump(seg["high"])
                b.line(seg["high"], high_s)
                b.jump(seg["low"])
                b.line(seg["low"], low_s)
        elif kind == "sine":
            n = int(seg.get("points_per_period", 40))
            period = seg["period_s"]
            t0, _ = b.now
            for i in range(1, n * seg["cycles"] + 1):
                ph = 2 * math.pi * i / n
                b.t.append(t0 + period * i / n)
                b.v.append(seg["offset"] + seg["amplitude"] * math.sin(ph))
        elif kind == "table":
            t0, _ = b.now
            for ti, vi in zip(seg["times_s"], seg["values"], strict=True):
                b.t.append(t0 + ti)
                b.v.append(vi)
        else:
            raise ValueError(f"unknown waveform segment kind {kind!r}")
    return Waveform(tuple(b.t), tuple(b.v))


def from_points(times: Sequence[float], values: Sequence[float]) -> Waveform:
    """Waveform straight from breakpoints (e.g. a CSV table)."""
    return Waveform(tuple(float(t) for t in times), tuple(float(v) for v in values))
