"""Tracking figures of a closed-loop (displacement-reference) run.

The *tracking window* runs from the reference's start (first sample with a
reference above zero) to the start of its final fall (the first sample of
the last unbroken run of decreasing reference values); the run's figures
are measured against the reference while it rises or holds:

- ``rmse_mm``, ``max_err_mm``: root-mean-square and largest absolute error
  displacement - reference over the window;
- ``overshoot_mm``, ``settling_s``: python-control's :func:`control.step_info`
  on the measured trace of the window, with the reference's value at the end
  of the window as the final value (overshoot in mm above it; settling time
  from the window start, 2 % band of the step);
- ``cooling_done_s``: time from the start of the final fall to martensite
  finish of the total displacement by the flat-tail rule
  (:func:`smarig.analysis.cycle.cycle_figures`), None when the trace ends
  before the tail is flat or the reference never falls.

Over the *whole reference* (first sample above zero to the last, so a sine's
or a staircase's falling legs count too):

- ``rmse_full_mm``, ``max_err_full_mm``;
- ``rmse_rising_mm``, ``max_err_rising_mm``, ``rmse_falling_mm``,
  ``max_err_falling_mm``: the samples split by the direction of the
  reference's last change (a hold belongs to the step or ramp before it;
  before any change the reference counts as rising);
- ``reversal_overshoot_mm``: the largest overshoot of any *leg* of the
  reference past the level the leg ends at, in the leg's direction (above it on
  a rising leg, below it on a falling one), 0 when there is none. A leg is a run
  of samples between reversals of the reference's direction; a change after a
  hold (a staircase's next step) also starts a new leg, so every step and
  every reversal is judged against its own level.

With stretches the reference cannot be followed in (``exclude``: the
``infeasible`` events a tracking run records from its feasibility check,
:func:`infeasible_windows`), ``rmse_feasible_mm`` and ``max_err_feasible_mm``
are the whole-reference figures without them and ``infeasible_s`` their total
length (None without such events).
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from smarig.analysis.cycle import cycle_figures
from smarig.errors import AnalysisError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrackingFigures:
    """Closed-loop figures (keys of ``tracking`` in ``smarig analyze --json``).

    Attributes
    ----------
    rmse_mm, max_err_mm, overshoot_mm : float, mm (the rise-and-hold window)
    settling_s : float or None, s (None: never settles within the window)
    cooling_done_s : float or None, s
    ref_start_s, ref_fall_s : float, s
        Tracking window (ref_fall_s = end of the run if the reference never falls).
    cooling_error : str
        Why cooling_done_s is None, else empty.
    ref_end_s : float, s
        Last sample with the reference above zero (end of the whole-reference window).
    rmse_full_mm, max_err_full_mm, rmse_rising_mm, max_err_rising_mm, rmse_falling_mm,
    max_err_falling_mm, reversal_overshoot_mm : float or None, mm
        Whole-reference figures (module docstring); None for a half with no samples.
    """

    rmse_mm: float
    max_err_mm: float
    overshoot_mm: float
    settling_s: float | None
    cooling_done_s: float | None
    ref_start_s: float
    ref_fall_s: float
    cooling_error: str = ""
    ref_end_s: float | None = None
    rmse_full_mm: float | None = None
    max_err_full_mm: float | None = None
    rmse_rising_mm: float | None = None
    max_err_rising_mm: float | None = None
    rmse_falling_mm: float | None = None
    max_err_falling_mm: float | None = None
    reversal_overshoot_mm: float | None = None
    rmse_feasible_mm: float | None = None
    max_err_feasible_mm: float | None = None
    infeasible_s: float | None = None

    def as_dict(self) -> dict[str, object]:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def final_fall_index(ref: np.ndarray) -> int | None:
    """Index of the first sample of the reference's last unbroken fall, or None if it never falls."""
    r = np.nan_to_num(ref, nan=0.0)
    dec = np.diff(r) < -1e-12
    idx = np.nonzero(dec)[0]
    if len(idx) == 0:
        return None
    j = int(idx[-1])
    while j > 0 and dec[j - 1]:
        j -= 1
    return j


_WINDOW = re.compile(r"infeasible (-?[0-9.]+)-(-?[0-9.]+) s")


def infeasible_windows(events: Sequence[dict]) -> list[tuple[float, float]]:
    """(start, end) s of the ``infeasible`` events of a run (its feasibility warnings)."""
    out = []
    for ev in events:
        if ev.get("kind") != "infeasible":
            continue
        m = _WINDOW.search(str(ev.get("detail", "")))
        if m:
            out.append((float(m.group(1)), float(m.group(2))))
    return out


def tracking_figures(t_s: np.ndarray, disp_mm: np.ndarray, ref_mm: np.ndarray,
                     exclude: Sequence[tuple[float, float]] = ()) -> TrackingFigures:
    """Tracking figures of a displacement trace against its reference (module docstring).

    Parameters
    ----------
    t_s : array, s
    disp_mm, ref_mm : array, mm (ref nan where there is none, counted as 0)
    exclude : sequence of (start, end), s
        Stretches left out of the feasible-part figures (module docstring).

    Raises
    ------
    AnalysisError
        No reference above zero, or a window shorter than 3 samples.
    """
    import control

    t = np.asarray(t_s, float)
    y = np.asarray(disp_mm, float)
    r = np.nan_to_num(np.asarray(ref_mm, float), nan=0.0)
    on = np.nonzero(r > 1e-9)[0]
    if len(on) == 0:
        raise AnalysisError(
            "tracking: expected a displacement reference above 0 mm (column ref_mm), got none"
        )
    i0 = int(on[0])
    j = final_fall_index(r)
    i1 = len(t) - 1 if j is None or j <= i0 else j
    w = slice(i0, i1 + 1)
    if i1 - i0 < 3:
        raise AnalysisError(
            f"tracking: window {t[i0]:.2f}..{t[i1]:.2f} s is shorter than 3 samples"
        )
    tw, yw, rw = t[w], y[w], r[w]
    good = np.isfinite(yw)
    err = yw[good] - rw[good]
    yfinal = float(rw[-1])
    step = abs(yfinal - float(yw[good][0])) or 1.0
    try:
        info = control.step_info(yw[good], timepts=tw[good] - tw[0], final_output=yfinal)
        overshoot = max(0.0, float(info["Overshoot"]) / 100.0 * step)
        settling = float(info["SettlingTime"])
    except (IndexError, ValueError) as exc:
        # step_info needs the trace to enter its rise band; a trace that never gets
        # there has no settling time, and its overshoot is what rises above the end value
        log.info("tracking: step_info not applicable (%s): no settling time", exc)
        overshoot = max(0.0, float(np.max(yw[good]) - yfinal))
        settling = float("nan")
    settling_v: float | None = settling if np.isfinite(settling) else None

    cooling: float | None = None
    why = ""
    if j is None or j <= i0:
        why = "the reference never falls"
    else:
        t_fall = float(t[j])
        ok = np.isfinite(y)
        try:
            fig = cycle_figures(t[ok], y[ok], float(t[i0]), t_fall, t_fall)
            cooling = fig.mf_s - t_fall
        except AnalysisError as exc:
            why = str(exc)
            log.info("tracking: no cooling_done_s: %s", exc)
    full = _full_reference(t, y, r, i0, int(on[-1]))
    if exclude:
        w = slice(i0, int(on[-1]) + 1)
        keep = np.ones(len(t), bool)
        for a, b in exclude:
            keep &= ~((t >= a) & (t <= b))
        kw = keep[w] & np.isfinite(y[w])
        e = (y[w] - r[w])[kw]
        full["rmse_feasible_mm"] = float(np.sqrt(np.mean(e**2))) if len(e) else None
        full["max_err_feasible_mm"] = float(np.max(np.abs(e))) if len(e) else None
        full["infeasible_s"] = float(np.sum(~keep[w]) * np.median(np.diff(t)))
    return TrackingFigures(
        rmse_mm=float(np.sqrt(np.mean(err**2))),
        max_err_mm=float(np.max(np.abs(err))),
        overshoot_mm=overshoot,
        settling_s=settling_v,
        cooling_done_s=cooling,
        ref_start_s=float(t[i0]),
        ref_fall_s=float(t[i1]),
        cooling_error=why,
        **full,
    )


def leg_direction(ref: np.ndarray) -> np.ndarray:
    """+1 / -1 per sample: the direction of the reference's last change (holds inherit it;
    +1 before the first change)."""
    d = np.sign(np.diff(np.asarray(ref, float), prepend=ref[0]))
    d[np.abs(np.diff(np.asarray(ref, float), prepend=ref[0])) < 1e-12] = 0
    out = np.empty(len(d))
    last = 1.0
    for k, v in enumerate(d):
        if v != 0:
            last = float(v)
        out[k] = last
    return out


def leg_starts(ref: np.ndarray, dirs: np.ndarray) -> list[int]:
    """First sample of each leg (module docstring): 0, each reversal of ``dirs``, and each
    change of the reference that follows a hold."""
    r = np.asarray(ref, float)
    out = [0]
    for i in range(1, len(r)):
        flip = dirs[i] != dirs[i - 1]
        after_hold = i >= 2 and abs(r[i] - r[i - 1]) > 1e-12 and abs(r[i - 1] - r[i - 2]) <= 1e-12
        if flip or after_hold:
            out.append(i)
    return out


def _full_reference(t: np.ndarray, y: np.ndarray, r: np.ndarray, i0: int, i_end: int) -> dict:
    w = slice(i0, i_end + 1)
    yw, rw = y[w], r[w]
    dirs = leg_direction(rw)
    good = np.isfinite(yw)
    err = yw - rw

    def rm(mask: np.ndarray) -> tuple[float | None, float | None]:
        e = err[mask & good]
        if len(e) == 0:
            return None, None
        return float(np.sqrt(np.mean(e**2))), float(np.max(np.abs(e)))

    full = rm(np.ones(len(yw), bool))
    up = rm(dirs > 0)
    down = rm(dirs < 0)
    over = 0.0
    starts = leg_starts(rw, dirs)
    bounds = [*starts, len(rw)]
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        seg = slice(a, b)
        ok = good[seg]
        if not ok.any():
            continue
        ex = dirs[a] * (yw[seg][ok] - rw[b - 1])
        over = max(over, float(np.max(ex)))
    return {
        "ref_end_s": float(t[i_end]),
        "rmse_full_mm": full[0],
        "max_err_full_mm": full[1],
        "rmse_rising_mm": up[0],
        "max_err_rising_mm": up[1],
        "rmse_falling_mm": down[0],
        "max_err_falling_mm": down[1],
        "reversal_overshoot_mm": over if good.any() else None,
    }
