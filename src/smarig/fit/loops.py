"""The displacement-voltage loops of a triangle profile, as figures a test or a report can compare.

The chapter 6 identification profile (configs/profile_ch6.yaml) is a train of
triangles from 0 V to decaying peaks and back. :func:`triangle_loops` splits a
run at the frames where the heating voltage returns to 0 and describes each
loop by what the chapter's figure shows:

- the heating branch, as the displacement at the end of each duty count's
  plateau on the way up (the quasi-static point of that voltage);
- the cooling branch, the same on the way down;
- the displacement at the start and the end of the loop (does it close?);
- the increase stage: how far the displacement still rises after the voltage
  has turned down (eqs. 6-7, 6-8: a small peak keeps transforming on cooling);
- the voltage at which the cooling branch has fallen halfway from its top to
  the loop's end (a later martensite start MS_i gives a higher voltage).

:func:`heating_spread` measures how far apart the heating branches of two
loops are where both are above every loop's residual displacement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smarig.types import PWM_MAX, SUPPLY_V


@dataclass(frozen=True)
class Loop:
    """One triangle's displacement-voltage loop.

    Attributes
    ----------
    t0_s, t1_s : float, s
        First and last frame of the triangle.
    peak_v : float, V
        Highest heating voltage.
    d_start_mm, d_end_mm : float, mm
        Displacement at the first and the last frame (both at 0 V).
    d_at_peak_v_mm : float, mm
        Displacement at the last frame of the highest voltage.
    d_max_mm : float, mm
        Largest displacement of the loop.
    increase_mm : float, mm
        ``d_max_mm - d_at_peak_v_mm``: the rise after the voltage turned down.
    v_half_cooling_v : float, V
        Voltage on the way down where the displacement first falls below halfway
        between ``d_max_mm`` and ``d_end_mm``.
    heating : dict of int -> float, mm
        Duty count -> displacement at the end of that count on the way up.
    cooling : dict of int -> float, mm
        Duty count -> displacement at the end of that count on the way down.
    """

    t0_s: float
    t1_s: float
    peak_v: float
    d_start_mm: float
    d_end_mm: float
    d_at_peak_v_mm: float
    d_max_mm: float
    increase_mm: float
    v_half_cooling_v: float
    heating: dict[int, float]
    cooling: dict[int, float]


def _plateau_ends(duty: np.ndarray, disp: np.ndarray) -> dict[int, float]:
    """Duty count -> displacement at the last frame of each run of equal counts (last run wins)."""
    out: dict[int, float] = {}
    change = np.nonzero(np.diff(duty) != 0)[0]
    ends = np.append(change, len(duty) - 1)
    for e in ends:
        out[int(duty[e])] = float(disp[e])
    return out


def triangle_loops(
    t_s: np.ndarray, duty_pwm: np.ndarray, disp_mm: np.ndarray, supply_v: float = SUPPLY_V
) -> list[Loop]:
    """Split a triangle-profile run into its loops (module docstring).

    A loop runs from the last frame at duty 0 before a rise to the last frame at
    0 before the next rise (the run's last frame for the last loop): its start
    and end are the wire at rest at 0 V, so a closed loop has ``d_end_mm`` near
    ``d_start_mm``. A trailing triangle that never returns to 0 is left out.
    """
    t = np.asarray(t_s, dtype=float)
    d = np.asarray(duty_pwm, dtype=float)
    y = np.asarray(disp_mm, dtype=float)
    rise = np.nonzero((d[1:] > 0) & (d[:-1] <= 0))[0]
    # each loop ends on the last frame at 0 before the next rise (or the run's last frame)
    ends = [int(r) for r in rise[1:]] + ([len(d) - 1] if len(d) and d[-1] <= 0 else [])
    loops = []
    for a_, b in zip(rise, ends, strict=False):
        a = int(a_)
        dd, yy = d[a : b + 1], y[a : b + 1]
        top = int(np.max(dd))
        ip = int(np.nonzero(dd == top)[0][-1])
        d_max = float(yy.max())
        half = 0.5 * (d_max + float(yy[-1]))
        below = np.nonzero(yy[ip:] < half)[0]
        v_half = supply_v * float(dd[ip + int(below[0])]) / PWM_MAX if len(below) else float("nan")
        loops.append(
            Loop(
                float(t[a]),
                float(t[b]),
                supply_v * top / PWM_MAX,
                float(yy[0]),
                float(yy[-1]),
                float(yy[ip]),
                d_max,
                d_max - float(yy[ip]),
                v_half,
                _plateau_ends(dd[: ip + 1], yy[: ip + 1]),
                _plateau_ends(dd[ip:], yy[ip:]),
            )
        )
    return loops


def heating_spread(a: Loop, b: Loop, floor_mm: float) -> float:
    """Largest difference, mm, between two loops' heating branches at the duty counts both
    reached, where both are above ``floor_mm`` (nan if there is no such count).

    Below the floor a branch still sits on the residual austenite the previous
    loop left (eq. 6-6: xi = max(xi, xi_h)), which differs from loop to loop."""
    common = [
        k
        for k in a.heating
        if k in b.heating and a.heating[k] > floor_mm and b.heating[k] > floor_mm
    ]
    if not common:
        return float("nan")
    return max(abs(a.heating[k] - b.heating[k]) for k in common)
