"""Displacement references (mm) for the tracking controllers: pure functions of time.

Every generator returns a :class:`Reference`, a piecewise-linear function of
device time (s) built on :mod:`smarig.control.waveform`: 0 mm before
``start_s``, its shape, then 0 mm again after its end (the final fall, where
the cooling comparison of the thesis's chapter 5 starts).

Generators (all displacements in mm, times in s):

- :func:`step`: ``level`` for ``duration_s`` (the thesis's step to 1.4 mm);
- :func:`ramp`: rise to ``level`` in ``rise_s``, hold ``hold_s``;
- :func:`square`: ``cycles`` periods between ``high`` and ``low``, ``duty``
  the fraction of each period at ``high`` (the thesis's suggested next test);
  ``first`` the level each period starts at (``"low"``: the last half-period
  is high, so the final fall comes from ``high``);
- :func:`triangle`: ``cycles`` rises to ``level`` and falls to ``low``, each
  taking half of ``period_s``;
- :func:`staircase`: ``steps`` equal steps up to ``level``, each held ``step_s``,
  then the same steps down; or, with ``levels``, those levels in order, each
  held ``step_s`` (a staircase with reversals inside the loop: minor loops);
- :func:`sine`: ``offset + amplitude sin(2 pi t / period_s + phase)`` for
  ``cycles`` periods (``phase_deg`` -90: it starts at its trough, with no jump
  from the trough up to the offset; ``lead_s``: first a ramp from 0 to the
  sine's first value over that time);
- :func:`table`: linear interpolation of (time, mm) points, times relative to ``start_s``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TypeVar

from smarig.control.waveform import Waveform, build

_T = TypeVar("_T")


@dataclass(frozen=True, slots=True)
class Reference:
    """A displacement reference: ``ref(t_s) -> mm``.

    Attributes
    ----------
    wave : Waveform
    start_s, end_s : float, s
        First rise and the end of the final fall.
    peak_mm : float, mm
        Largest value (what the wires must deliver together).
    """

    wave: Waveform
    start_s: float
    end_s: float
    peak_mm: float

    def __call__(self, t_s: float) -> float:
        return self.wave(t_s)

    def ramp_change(self, t0_s: float, t1_s: float) -> float:
        """mm the reference changes from t0 to t1 along its ramps (steps left out)."""
        return self.wave.ramp_change(t0_s, t1_s)

    def slope(self, t_s: float) -> float:
        """mm/s of the piece in effect at ``t_s`` (0 on holds and after the end)."""
        return self.wave.slope(t_s)


def _make(segments: Iterable[dict], start_s: float) -> Reference:
    segs = [dict(kind="hold", value=0.0, duration_s=0.0), *segments,
            dict(kind="hold", value=0.0, duration_s=0.0)]
    w = build(segs, start_s=start_s, initial=0.0)
    return Reference(w, start_s, w.end_s, max(w.values))


def step(level: float, duration_s: float, start_s: float = 5.0) -> Reference:
    return _make([dict(kind="hold", value=level, duration_s=duration_s)], start_s)


def ramp(level: float, rise_s: float, hold_s: float, start_s: float = 5.0) -> Reference:
    return _make([dict(kind="ramp", to=level, duration_s=rise_s),
                  dict(kind="hold", value=level, duration_s=hold_s)], start_s)


def square(high: float, period_s: float, cycles: int = 1, low: float = 0.0, duty: float = 0.5,
           start_s: float = 5.0, first: str = "high") -> Reference:
    if first == "high":
        return _make([dict(kind="square", high=high, low=low, period_s=period_s, cycles=cycles,
                           duty=duty)], start_s)
    if first != "low":
        raise ValueError(f"square: first must be 'high' or 'low', got {first!r}")
    high_s = period_s * duty
    segs = []
    for _ in range(cycles):
        segs += [dict(kind="hold", value=low, duration_s=period_s - high_s),
                 dict(kind="hold", value=high, duration_s=high_s)]
    return _make(segs, start_s)


def triangle(level: float, period_s: float, cycles: int = 1, low: float = 0.0,
             start_s: float = 5.0) -> Reference:
    slope = 2 * abs(level - low) / period_s
    return _make([dict(kind="triangles", peaks=[level] * cycles, trough=low, slope_per_s=slope)],
                 start_s)


def staircase(level: float, steps: int, step_s: float, start_s: float = 5.0,
              levels: Sequence[float] | None = None) -> Reference:
    if levels:
        return _make([dict(kind="hold", value=float(v), duration_s=step_s) for v in levels],
                     start_s)
    up = [dict(kind="hold", value=level * (i + 1) / steps, duration_s=step_s) for i in range(steps)]
    down = [dict(kind="hold", value=level * i / steps, duration_s=step_s)
            for i in range(steps - 1, 0, -1)]
    return _make(up + down, start_s)


def sine(offset: float, amplitude: float, period_s: float, cycles: int = 1,
         start_s: float = 5.0, phase_deg: float = 0.0, lead_s: float = 0.0) -> Reference:
    import math

    if lead_s > 0.0:
        first = offset + amplitude * math.sin(math.radians(phase_deg))
        body = sine(offset, amplitude, period_s, cycles, start_s + lead_s, phase_deg)
        lead = [dict(kind="ramp", to=first, duration_s=lead_s)]
        segs = lead + [dict(kind="table", times_s=[t - body.wave.times[1] for t in
                                                   body.wave.times[1:-1]],
                            values=list(body.wave.values[1:-1]))]
        return _make(segs, start_s)
    if phase_deg == 0.0:
        return _make([dict(kind="hold", value=offset, duration_s=0.0),
                      dict(kind="sine", offset=offset, amplitude=amplitude, period_s=period_s,
                           cycles=cycles)], start_s)
    import math

    n = 200 * cycles
    ph = math.radians(phase_deg)
    ts = [period_s * cycles * i / n for i in range(n + 1)]
    vs = [offset + amplitude * math.sin(2 * math.pi * t / period_s + ph) for t in ts]
    return _make([dict(kind="table", times_s=ts, values=vs)], start_s)


def table(times_s: Sequence[float], values_mm: Sequence[float], start_s: float = 0.0) -> Reference:
    return _make([dict(kind="table", times_s=list(times_s), values=list(values_mm))], start_s)


def segments(segs: Iterable[dict], start_s: float = 5.0) -> Reference:
    """Any :func:`smarig.control.waveform.build` segments, in mm."""
    return _make(list(segs), start_s)


def _given(v: _T | None) -> _T:
    """``v``, which ``from_fields``'s check of the fields a kind needs has found set."""
    if v is None:
        raise ValueError("a reference misses a field it needs")
    return v


def from_fields(kind: str, start_s: float = 5.0, level_mm: float | None = None,
                low_mm: float = 0.0, duration_s: float | None = None, rise_s: float | None = None,
                period_s: float | None = None, cycles: int = 1, duty: float = 0.5,
                first: str = "high",
                steps: int | None = None, step_s: float | None = None,
                amplitude_mm: float | None = None, offset_mm: float | None = None,
                phase_deg: float = 0.0, lead_s: float = 0.0,
                levels_mm: Sequence[float] | None = None,
                segs: Sequence[dict] | None = None,
                points: tuple[Sequence[float], Sequence[float]] | None = None) -> Reference:
    """The reference a recipe's ``reference:`` section names (fields as in the recipe).

    Raises
    ------
    ValueError
        ``kind`` is unknown or a field it needs is missing.
    """
    need = {"step": (level_mm, duration_s), "ramp": (level_mm, rise_s, duration_s),
            "square": (level_mm, period_s), "triangle": (level_mm, period_s),
            "staircase": (step_s,) if levels_mm else (level_mm, steps, step_s), "sine": (offset_mm, amplitude_mm, period_s),
            "table": (points,), "segments": (segs,)}
    if kind not in need:
        raise ValueError(f"unknown reference kind {kind!r} (known: {', '.join(need)})")
    if any(v is None for v in need[kind]):
        raise ValueError(f"a {kind} reference misses a field it needs")
    if kind == "step":
        return step(_given(level_mm), _given(duration_s), start_s)
    if kind == "ramp":
        return ramp(_given(level_mm), _given(rise_s), _given(duration_s), start_s)
    if kind == "square":
        return square(_given(level_mm), _given(period_s), cycles, low_mm, duty, start_s, first)
    if kind == "triangle":
        return triangle(_given(level_mm), _given(period_s), cycles, low_mm, start_s)
    if kind == "staircase":
        return staircase(level_mm or 0.0, steps or 1, _given(step_s), start_s, levels_mm)
    if kind == "sine":
        return sine(_given(offset_mm), _given(amplitude_mm), _given(period_s), cycles, start_s,
                    phase_deg, lead_s)
    if kind == "table":
        xs, ys = _given(points)
        return table(xs, ys, start_s)
    return segments(_given(segs), start_s)
