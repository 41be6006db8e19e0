"""The major-loop test's rules and resistance fall rates, on plain arrays.

:func:`smarig.analysis.identify.phase_resistances` refuses a binary cycle that
is not a major loop by these rules (its module docstring); the plant's
calibration (:mod:`smarig.plant.calibrate`) uses :func:`end_fall_ratio` on
noise-free simulated traces. Nothing here reads a run or a file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MajorLoopRules:
    """Thresholds of the major-loop test and the resistance read-out (module docstring).

    Attributes
    ----------
    pre_s : float, s
        Pre-heating window for R_mf.
    cutoff_hz : float, Hz
        Zero-phase low-pass cut-off (None: the run's filter.cutoff_hz, else 2 Hz).
    order : int
        Butterworth order.
    tol_ohm : float, ohm
        Smallest tolerance for "within R_af" (3 noise sigmas if larger).
    short_fraction : float
        Refuse a loop whose resistance still falls at heating off faster than this fraction
        of the mean fall rate.
    end_window_s : float, s
        Window before heating off for that slope.
    overheat_s : float, s
        Longest heating after the end of the fall.
    ms_window_s : float, s
        Half-width of the window around point d of the quadratic fit that reads R_ms.
    """

    pre_s: float = 3.0
    cutoff_hz: float | None = None
    order: int = 3
    tol_ohm: float = 0.002
    short_fraction: float = 0.5
    end_window_s: float = 0.5
    overheat_s: float = 1.5
    ms_window_s: float = 1.5


def peak_and_trough(r: np.ndarray, drop_ohm: float) -> tuple[int | None, int | None]:
    """Indices of R_as and R_af in the resistance while heating.

    R_as is the running maximum at the first sample ``drop_ohm`` below it (the fall on
    contraction has begun); R_af is the lowest value after it, up to the first sample
    ``drop_ohm`` above the running minimum (an overheated wire's resistance rises again) or the
    end of heating. (None, None) if the resistance never falls by ``drop_ohm``.
    """
    peak = np.maximum.accumulate(r)
    falls = np.nonzero(r < peak - drop_ohm)[0]
    if len(falls) == 0:
        return None, None
    i_as = int(np.argmax(r[: falls[0] + 1]))
    tail = r[i_as:]
    low = np.minimum.accumulate(tail)
    rises = np.nonzero(tail > low + drop_ohm)[0]
    stop = int(rises[0]) if len(rises) else len(tail)
    return i_as, i_as + int(np.argmin(tail[:stop]))


def fall_rates(
    t: np.ndarray,
    rf: np.ndarray,
    heat: np.ndarray,
    i_as: int,
    i_af: int,
    tol: float,
    heat_off_s: float,
    rules: MajorLoopRules,
) -> tuple[float, float, float]:
    """(t_end, mean fall rate R_as -> R_af, fall rate over the last end_window_s of heating)."""
    fall = heat[(heat >= i_as) & (heat <= i_af)]
    r_as, r_af = float(rf[i_as]), float(rf[i_af])
    i_end = int(fall[int(np.argmax(rf[fall] <= r_af + tol))])
    t_end = float(t[i_end])
    mean_rate = (r_as - r_af) / max(t_end - float(t[i_as]), float(np.median(np.diff(t))))
    last = heat[t[heat] >= heat_off_s - rules.end_window_s]
    end_rate = -float(np.polyfit(t[last], rf[last], 1)[0]) if len(last) >= 3 else 0.0
    return t_end, mean_rate, end_rate


def end_fall_ratio(
    t: np.ndarray,
    r_ohm: np.ndarray,
    heat_on_s: float,
    heat_off_s: float,
    rules: MajorLoopRules = MajorLoopRules(),
) -> float:
    """Fall rate of R at heating off over its mean fall rate, on a noise-free trace.

    The quantity :func:`phase_resistances` refuses above ``rules.short_fraction`` (too
    short a pulse), without the filter and noise tolerance: for traces of the simulated
    plant (the calibration's "3 s is SMA2's major loop"). nan without a fall.
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(r_ohm, dtype=float)
    heat = np.nonzero((t >= heat_on_s) & (t <= heat_off_s))[0]
    if len(heat) < 5:
        return float("nan")
    i_pk, i_lo = peak_and_trough(r[heat], 3.0 * rules.tol_ohm)
    if i_pk is None or i_lo is None:
        return float("nan")
    _, mean_rate, end_rate = fall_rates(
        t, r, heat, int(heat[i_pk]), int(heat[i_lo]), rules.tol_ohm, heat_off_s, rules
    )
    return end_rate / mean_rate if mean_rate > 0 else float("nan")
