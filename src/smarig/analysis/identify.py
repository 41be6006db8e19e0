"""Phase resistances and stroke of a wire from a major binary loop (thesis chapter 4).

On the resistance-displacement loop of one binary cycle (``smarig identify``):

- ``R_mf`` (martensite finish, cold): mean raw resistance over the
  ``pre_s`` seconds before heating on (10 % trimmed: the ADC steps are
  dithered by the noise, so a mean resolves below one step where a median
  cannot);
- ``R_as`` (austenite start): the peak of the resistance while heating (R
  rises with temperature in martensite, then falls once the wire contracts):
  the running maximum when the resistance first falls ``3 tol`` below it;
- ``R_af`` (austenite finish): the lowest resistance after R_as while
  heating, up to where it rises ``3 tol`` above its running minimum (an
  overheated wire's resistance rises again, possibly above R_as);
- ``R_ms`` (martensite start): the resistance at point d, where the
  displacement has fallen to 90 % of its maximum on cooling (the thesis's
  criterion, :func:`smarig.analysis.cycle.cycle_figures`), read from a
  least-squares quadratic through the raw resistance within ``ms_window_s``
  of d (``numpy.polynomial.Polynomial.fit``). One sample of the zero-phase
  filtered trace still carries noise of the order of the ADC step, and R_ms
  is the set point of the PRFC and PRDFC holds: the local fit reads it much
  closer to the wire's true R than the sample at d (docs/analysis.md has
  the figures);
- ``stroke_mm``: the cycle's maximum displacement above the pre-heating level.

Resistances are read from the raw resistance passed forwards and backwards
through the run's Butterworth low-pass (3rd order, 2 Hz by default:
``scipy.signal.filtfilt``), so the corners carry no filter lag.

A loop is *major* when the transformation has finished before heating off
and the wire was not kept hot long after it. With ``t_end``, the first time
the filtered resistance comes within ``tol`` of R_af (the end of the fall),
the loop is refused

- as *too short a pulse* when the resistance still falls at heating off
  faster than ``short_fraction`` of its mean fall rate from R_as to R_af
  (slope over the last ``end_window_s`` of heating);
- as *overheated* when heating went on for more than ``overheat_s`` after
  ``t_end``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Polynomial
from scipy.signal import butter, filtfilt
from scipy.stats import trim_mean

from smarig.analysis.major_loop import MajorLoopRules, fall_rates, peak_and_trough
from smarig.analysis.runs import CycleResult, analyze_cycles
from smarig.errors import AnalysisError
from smarig.record import RunData

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class IdentifiedPhase:
    """Corner resistances (ohm) and stroke (mm) of one wire as read from a recorded run, with
    where they were read (s). The controllers take the corners alone
    (:class:`smarig.control.prfc.PhaseResistances`)."""

    wire: str
    r_mf_ohm: float
    r_as_ohm: float
    r_af_ohm: float
    r_ms_ohm: float
    stroke_mm: float
    heat_on_s: float
    t_as_s: float
    t_af_s: float
    t_ms_s: float
    fall_end_s: float

    def as_json(self) -> dict[str, object]:
        """The ``smarig identify --json`` object (the keys of docs/analysis.md, "identify")."""
        return {
            "wire": self.wire,
            "R_mf_ohm": round(self.r_mf_ohm, 5),
            "R_as_ohm": round(self.r_as_ohm, 5),
            "R_af_ohm": round(self.r_af_ohm, 5),
            "R_ms_ohm": round(self.r_ms_ohm, 5),
            "stroke_mm": round(self.stroke_mm, 4),
        }


def zero_phase_r(
    t: np.ndarray, r_raw: np.ndarray, cutoff_hz: float = 2.0, order: int = 3
) -> np.ndarray:
    """Raw resistance low-passed forwards and backwards (no lag), ohm; gaps interpolated."""
    r = np.asarray(r_raw, float)
    good = np.isfinite(r)
    if np.count_nonzero(good) < 2:
        raise AnalysisError(
            "identify: expected a measured resistance, got fewer than 2 valid samples"
        )
    r = np.interp(t, t[good], r[good])
    fs = 1.0 / float(np.median(np.diff(t)))
    if cutoff_hz >= 0.5 * fs:
        return r
    b, a = butter(order, cutoff_hz / (0.5 * fs))
    if len(r) <= 3 * max(len(a), len(b)):
        return r
    return filtfilt(b, a, r)


def _cutoff(run: RunData, rules: MajorLoopRules) -> float:
    if rules.cutoff_hz is not None:
        return rules.cutoff_hz
    try:
        return float(run.run_meta.filter["cutoff_hz"])
    except (KeyError, TypeError, ValueError):
        return 2.0


@dataclass(frozen=True)
class HeatingCorners:
    """What the heating part of one binary pulse gives (:func:`heating_corners`)."""

    r_mf: float
    r_as: float
    r_af: float
    i_as: int
    i_af: int
    t_end: float


def heating_corners(t: np.ndarray, r_raw: np.ndarray, heat_on_s: float, heat_off_s: float,
                    rules: MajorLoopRules = MajorLoopRules(), cutoff_hz: float = 2.0
                    ) -> HeatingCorners:
    """R_mf, R_as and R_af of a pulse heated from ``heat_on_s`` to ``heat_off_s``, from its
    heating alone; refuses a pulse too short or overheated (the major-loop test's heating
    half, module docstring). The record may end any time after heating off (commissioning
    asks while the wire cools).

    Raises
    ------
    AnalysisError
        No pre-heating window, no transformation, too short a pulse, or overheated.
    """
    pre = (t >= heat_on_s - rules.pre_s) & (t < heat_on_s) & np.isfinite(r_raw)
    if np.count_nonzero(pre) < 3:
        raise AnalysisError(
            f"expected at least 3 resistance samples in the {rules.pre_s:g} s "
            f"before heating on, got {np.count_nonzero(pre)}"
        )
    r_mf = float(trim_mean(r_raw[pre], 0.1))
    rf = zero_phase_r(t, r_raw, cutoff_hz, rules.order)
    sigma = float(np.std(rf[pre])) if np.count_nonzero(pre) > 3 else 0.0
    tol = max(rules.tol_ohm, 3.0 * sigma)

    heat = np.nonzero((t >= heat_on_s) & (t <= heat_off_s))[0]
    if len(heat) < 5:
        raise AnalysisError(f"expected at least 5 samples while heating, got {len(heat)}")
    i_pk, i_lo = peak_and_trough(rf[heat], 3.0 * tol)
    if i_pk is None or i_lo is None:
        fell = float(np.max(np.maximum.accumulate(rf[heat]) - rf[heat]))
        raise AnalysisError(
            f"resistance fell only {1e3 * fell:.1f} mOhm while heating "
            f"(expected a fall of at least {3e3 * tol:.1f} mOhm): no transformation, "
            "heating too weak or too short"
        )
    i_as, i_af = int(heat[i_pk]), int(heat[i_lo])
    r_as, r_af = float(rf[i_as]), float(rf[i_af])
    t_end, mean_rate, end_rate = fall_rates(t, rf, heat, i_as, i_af, tol, heat_off_s, rules)
    if end_rate > rules.short_fraction * mean_rate:
        raise AnalysisError(
            f"not a major loop: too short a pulse ({heat_off_s - heat_on_s:.2f} s): at heating "
            f"off the resistance still fell at {1e3 * end_rate:.1f} mOhm/s, more than "
            f"{rules.short_fraction:.0%} of its mean fall rate {1e3 * mean_rate:.1f} mOhm/s; "
            f"heat longer: try {heat_off_s - heat_on_s + 0.5:.1f} s (the thesis's wires needed 5 s "
            "(SMA1) and 3 s (SMA2) at 5 V; the simulated SMA2 needs 3.5 s for identify)"
        )
    if heat_off_s - t_end > rules.overheat_s:
        raise AnalysisError(
            f"not a major loop: overheated: heating went on {heat_off_s - t_end:.2f} s after the "
            f"resistance stopped falling at {t_end:.2f} s (at most {rules.overheat_s:g} s allowed); "
            f"shorten the pulse to about {t_end - heat_on_s + 0.5:.1f} s"
        )
    return HeatingCorners(r_mf, r_as, r_af, i_as, i_af, t_end)


def phase_resistances(
    run: RunData, result: CycleResult, rules: MajorLoopRules = MajorLoopRules()
) -> IdentifiedPhase:
    """Corner resistances of one analysed binary cycle; refuses a loop that is not major.

    Raises
    ------
    AnalysisError
        The cycle could not be analysed, there is no pre-heating window, or the loop is not major.
    """
    c, fig = result.cycle, result.figures
    where = f"{run.path}: wire {c.wire}, cycle heated at {c.heat_on_s:.2f} s"
    if fig is None:
        raise AnalysisError(f"{where}: cannot read a loop: {result.error}")
    if c.release_s > c.heat_off_s + 1e-6:
        raise AnalysisError(
            f"{where}: expected a binary cycle (power cut at heating off, {c.heat_off_s:.2f} s), got a wire "
            f"held until {c.release_s:.2f} s: identify phase resistances on a binary run"
        )
    t = run.t
    r_raw = run.wire(c.wire, "r_raw_ohm")
    try:
        h = heating_corners(t, r_raw, c.heat_on_s, c.heat_off_s, rules, _cutoff(run, rules))
    except AnalysisError as exc:
        raise AnalysisError(f"{where}: {exc}") from None
    r_mf, r_as, r_af, i_as, i_af, t_end = h.r_mf, h.r_as, h.r_af, h.i_as, h.i_af, h.t_end
    near_d = (np.abs(t - fig.ms_s) <= rules.ms_window_s) & np.isfinite(r_raw)
    if np.count_nonzero(near_d) < 5:
        raise AnalysisError(
            f"{where}: expected resistance readings within {rules.ms_window_s:g} s of martensite "
            f"start at {fig.ms_s:.2f} s, got {np.count_nonzero(near_d)} (measurement pulse off "
            "while cooling?)"
        )
    local = Polynomial.fit(t[near_d], r_raw[near_d], 2 if np.count_nonzero(near_d) >= 8 else 1)
    r_ms = float(local(fig.ms_s))
    return IdentifiedPhase(
        wire=c.wire,
        r_mf_ohm=r_mf,
        r_as_ohm=r_as,
        r_af_ohm=r_af,
        r_ms_ohm=r_ms,
        stroke_mm=fig.max_disp_mm,
        heat_on_s=c.heat_on_s,
        t_as_s=float(t[i_as]),
        t_af_s=float(t[i_af]),
        t_ms_s=fig.ms_s,
        fall_end_s=t_end,
    )


def identify_run(
    run: RunData, rules: MajorLoopRules = MajorLoopRules(), wires: list[str] | None = None
) -> list[IdentifiedPhase]:
    """Phase resistances of each heated wire of ``run`` from its first analysable cycle.

    Raises
    ------
    AnalysisError
        A wire has no cycle, or its first cycle is not a major loop (message gives the reason).
    """
    results = analyze_cycles(run)
    out = []
    chosen = [w for w in run.wires if wires is None or w in wires]
    heated = {r.cycle.wire for r in results}
    if not heated & set(chosen):
        raise AnalysisError(
            f"{run.path}: no heating cycle of {', '.join(chosen) or 'any wire'} "
            "(expected a binary run: heat_on/heat_off events or duty edges)"
        )
    for w in chosen:
        mine = [r for r in results if r.cycle.wire == w]
        if not mine:
            if wires is not None:
                raise AnalysisError(f"{run.path}: wire {w} was never heated")
            continue
        out.append(phase_resistances(run, mine[0], rules))
    return out


def fragment_yaml(values: list[IdentifiedPhase]) -> str:
    """The recipe fragment PRFC and PRDFC recipes include (docs/analysis.md), as YAML text."""
    lines = [
        "# Phase resistances identified by smarig identify (ohm; stroke in mm).",
        "controller:",
        "  phase_resistances:",
    ]
    for v in values:
        lines.append(f"    {v.wire}:")
        for key in ("r_mf_ohm", "r_as_ohm", "r_af_ohm", "r_ms_ohm"):
            lines.append(f"      {key}: {getattr(v, key):.5f}")
        lines.append(f"      stroke_mm: {v.stroke_mm:.4f}")
    return "\n".join(lines) + "\n"
