"""Latency and cycle figures of one binary heating cycle, by the thesis's criteria (chapter 3).

Given a displacement trace (contraction positive) and the heating times,
:func:`cycle_figures` finds

- point b, stroke start: the trace leaves the bottom of the pre-stroke dip
  (thermal expansion, about -0.08 mm) upwards;
- the cycle's maximum displacement;
- point d, martensite start (ms_s): first time after release, and after the
  maximum, that the displacement falls below 90 % of that maximum;
- point f, martensite finish (mf_s): where the cooling curve meets the
  horizontal line along the flat tail (the tail level is the trace's offset).

Detection rules (all on the displacement relative to the pre-heating
baseline, smoothed by a centred moving average of ``smooth_samples`` samples,
so no time shift):

- noise level sigma: robust (MAD) standard deviation of the first differences
  of the raw pre-heating samples, divided by sqrt(2); ``delta``, the
  tolerance for "meets a line", is the larger of ``meet_fraction`` times the
  maximum displacement and 4 sigma / sqrt(smooth_samples);
- b: the dip bottom is the lowest smoothed value between heating on and the
  first crossing of half the maximum; b is the last time before that crossing
  at which the smoothed trace is within delta of the bottom (linear
  interpolation between samples);
- f: the tail level is the median of the last ``tail_s`` seconds; the tail
  must be flat (a straight-line fit over it changes by less than delta) or
  :class:`~smarig.errors.AnalysisError` is raised; f is the first time after
  d at which the smoothed trace comes within delta of the tail level.

Times are in s, displacements in mm.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from smarig.errors import AnalysisError

log = logging.getLogger(__name__)

MS_FRACTION = 0.9  # the thesis's 90 % rule for martensite start


@dataclass(frozen=True)
class CycleFigures:
    """Figures of one binary cycle; keys are those of ``smarig analyze`` (docs/analysis.md).

    Attributes
    ----------
    heat_on_s, heat_off_s, release_s : float, s
        Heating on, heating off, and the time cooling is allowed to begin
        (= heat_off_s for binary control).
    T_ab_s : float, s
        Latency on heating, b - heat_on.
    T_bc_s : float, s
        Stroke while heating, heat_off - b (T_ab + T_bc = heating time).
    T_cd_s : float, s
        Latency on cooling, ms_s - release_s.
    T_df_s : float, s
        Extension, mf_s - ms_s.
    cycle_s : float, s
        (heat_off - heat_on) + (mf_s - release_s), eq. 4-1 when release = heat_off.
    max_disp_mm : float, mm
        Maximum displacement of the cycle above the pre-heating baseline.
    ms_disp_mm : float, mm
        90 % of the maximum, the level that defines d.
    ms_s, mf_s : float, s
        Martensite start (d) and finish (f) times.
    offset_mm : float, mm
        Tail level minus the pre-heating baseline.
    b_s : float, s
        Stroke start (b).
    """

    heat_on_s: float
    heat_off_s: float
    release_s: float
    T_ab_s: float
    T_bc_s: float
    T_cd_s: float
    T_df_s: float
    cycle_s: float
    max_disp_mm: float
    ms_disp_mm: float
    ms_s: float
    mf_s: float
    offset_mm: float
    b_s: float

    def as_dict(self) -> dict[str, float]:
        """Plain dict with the JSON keys."""
        return asdict(self)


def _crossing(t: np.ndarray, y: np.ndarray, i: int, level: float) -> float:
    """Time where y crosses ``level`` between samples i and i+1 (linear interpolation)."""
    if i + 1 >= len(t):
        return float(t[i])
    y0, y1 = float(y[i]), float(y[i + 1])
    if y1 == y0:
        return float(t[i])
    w = min(max((level - y0) / (y1 - y0), 0.0), 1.0)
    return float(t[i] + w * (t[i + 1] - t[i]))


def noise_sigma(y: np.ndarray) -> float:
    """Robust white-noise standard deviation of a trace segment (MAD of first differences / sqrt 2)."""
    if len(y) < 4:
        return 0.0
    d = np.diff(y)
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def cycle_figures(
    t_s: np.ndarray,
    disp_mm: np.ndarray,
    heat_on_s: float,
    heat_off_s: float,
    release_s: float | None = None,
    end_s: float | None = None,
    *,
    meet_fraction: float = 0.03,
    smooth_samples: int = 5,
    tail_s: float = 5.0,
    min_stroke_mm: float = 0.02,
) -> CycleFigures:
    """Latency and cycle figures of one heating cycle in a displacement trace.

    Parameters
    ----------
    t_s : array, s
        Sample times, strictly increasing.
    disp_mm : array, mm
        Displacement, contraction positive (any zero; the pre-heating median is the baseline).
    heat_on_s, heat_off_s : float, s
        Heating on and off.
    release_s : float, s, optional
        When cooling is allowed to start (defaults to ``heat_off_s``; PRFC holds a wire
        past heating off and releases it later).
    end_s : float, s, optional
        Ignore samples after this time (e.g. the next cycle's heating on).
    meet_fraction : float
        Tolerance for "meets a line", as a fraction of the maximum displacement.
    smooth_samples : int
        Centred moving-average window, samples (1 = none).
    tail_s : float, s
        Length of the flat tail at the end of the trace.
    min_stroke_mm : float, mm
        Smaller maxima count as "no stroke".

    Raises
    ------
    AnalysisError
        Inconsistent inputs, no stroke, no martensite start before the end of
        the trace, or a tail that is not flat yet.
    """
    t = np.asarray(t_s, dtype=float)
    y_raw = np.asarray(disp_mm, dtype=float)
    if t.ndim != 1 or t.shape != y_raw.shape:
        raise AnalysisError(
            f"cycle_figures: expected 1-D t_s and disp_mm of equal length, got shapes {t.shape} and {y_raw.shape}"
        )
    if end_s is not None:
        keep = t <= end_s
        t, y_raw = t[keep], y_raw[keep]
    if len(t) < 10:
        raise AnalysisError(f"cycle_figures: expected at least 10 samples, got {len(t)}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y_raw))):
        raise AnalysisError("cycle_figures: t_s and disp_mm must be finite (got nan or inf)")
    if np.any(np.diff(t) <= 0):
        raise AnalysisError("cycle_figures: t_s must be strictly increasing")
    release = heat_off_s if release_s is None else float(release_s)
    if not (t[0] <= heat_on_s < heat_off_s <= release < t[-1]):
        raise AnalysisError(
            "cycle_figures: expected trace start <= heat_on < heat_off <= release < trace end, got "
            f"{t[0]:.3f} <= {heat_on_s:.3f} < {heat_off_s:.3f} <= {release:.3f} < {t[-1]:.3f} s"
        )

    pre = t < heat_on_s
    if np.count_nonzero(pre) >= 1:
        baseline = float(np.median(y_raw[pre]))
    else:
        baseline = float(y_raw[0])
    y_raw = y_raw - baseline
    w = max(int(smooth_samples), 1)
    y = uniform_filter1d(y_raw, size=w, mode="nearest") if w > 1 else y_raw
    sigma = noise_sigma(y_raw[pre]) if np.count_nonzero(pre) >= 4 else 0.0

    after_on = t >= heat_on_s
    i_on = int(np.argmax(after_on))
    i_pk = i_on + int(np.argmax(y[i_on:]))
    y_max = float(y[i_pk])
    if y_max < max(min_stroke_mm, 6.0 * sigma):
        raise AnalysisError(
            f"cycle_figures: no stroke: the displacement rose at most {y_max:.4f} mm after heating on "
            f"at {heat_on_s:.2f} s (expected at least {max(min_stroke_mm, 6.0 * sigma):.4f} mm)"
        )
    delta = max(meet_fraction * y_max, 4.0 * sigma / math.sqrt(w), 1e-9)

    # Point b: leaves the bottom of the pre-stroke dip.
    half = np.nonzero(y[i_on:] >= 0.5 * y_max)[0]
    i_half = i_on + int(half[0])
    seg = y[i_on : i_half + 1]
    bottom = float(seg.min())
    below = np.nonzero(seg <= bottom + delta)[0]
    i_b = i_on + int(below[-1])
    b_s = max(_crossing(t, y, i_b, bottom + delta), heat_on_s)

    # Point d: first fall below 90 % of the maximum after release and after the maximum.
    ms_level = MS_FRACTION * y_max
    i_from = max(int(np.searchsorted(t, release, side="left")), i_pk)
    falls = np.nonzero(y[i_from:] < ms_level)[0]
    if len(falls) == 0:
        raise AnalysisError(
            f"cycle_figures: the displacement never fell below 90 % of its maximum "
            f"({ms_level:.4f} mm) between release at {release:.2f} s and the trace end at {t[-1]:.2f} s"
        )
    i_d = i_from + int(falls[0])
    ms_s = _crossing(t, y, i_d - 1, ms_level) if i_d > i_from else float(t[i_d])

    # Point f: meets the flat tail.
    tail = t >= t[-1] - tail_s
    if np.count_nonzero(tail) < 3 or t[-1] - tail_s <= ms_s:
        raise AnalysisError(
            f"cycle_figures: trace ends before the tail is flat: martensite start at {ms_s:.2f} s "
            f"leaves less than the {tail_s:.1f} s tail before the end at {t[-1]:.2f} s"
        )
    tail_level = float(np.median(y_raw[tail]))
    slope = float(np.polyfit(t[tail], y_raw[tail], 1)[0])
    if abs(slope) * tail_s > delta:
        raise AnalysisError(
            f"cycle_figures: trace ends before the tail is flat: over the last {tail_s:.1f} s the "
            f"displacement still changes by {slope * tail_s:+.4f} mm (tolerance {delta:.4f} mm)"
        )
    meets = np.nonzero(y[i_d:] <= tail_level + delta)[0]
    if len(meets) == 0:
        raise AnalysisError(
            f"cycle_figures: the cooling curve never came within {delta:.4f} mm of the tail level "
            f"{tail_level:.4f} mm before the trace end at {t[-1]:.2f} s"
        )
    i_f = i_d + int(meets[0])
    mf_s = _crossing(t, y, i_f - 1, tail_level + delta) if i_f > i_d else float(t[i_f])

    fig = CycleFigures(
        heat_on_s=float(heat_on_s),
        heat_off_s=float(heat_off_s),
        release_s=release,
        T_ab_s=b_s - heat_on_s,
        T_bc_s=heat_off_s - b_s,
        T_cd_s=ms_s - release,
        T_df_s=mf_s - ms_s,
        cycle_s=(heat_off_s - heat_on_s) + (mf_s - release),
        max_disp_mm=y_max,
        ms_disp_mm=ms_level,
        ms_s=ms_s,
        mf_s=mf_s,
        offset_mm=tail_level,
        b_s=b_s,
    )
    log.debug("cycle figures: %s (delta %.4f mm, sigma %.4f mm)", fig, delta, sigma)
    return fig
