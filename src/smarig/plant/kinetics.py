"""Phase kinetics: the modified Liang-Rogers model with major and minor loops (thesis eqs. 6-4 to 6-15).

State of one wire is its austenite fraction xi in [0, 1] plus the branch it is
on. The rules, applied at every new temperature T (°C):

Heating (T rising), eq. 6-6
    xi = max(xi, xi_h(T)), xi_h the major heating cosine (eq. 6-4). A wire
    that is below the major heating curve stays where it is until the curve
    catches up, so reheating after a partial cooling is continuous. If xi grew
    during the heating phase the phase is "engaged".

Cooling (T falling)
    At the reversal after an engaged heating phase a new loop i starts at the
    peak (T_i, xi_r). Its martensite start MS_i comes from eq. 6-13 (the
    NT polynomial) for T_minors <= T_i <= T_minorf, else from eq. 6-14
    (MS_i = q xi_h(T_i) + e). Within the polynomial range the loop has an
    increase stage: xi rises by j_i (T_i - T) / (T_i - T_ii) down to T_ii
    (eqs. 6-7, 6-8), then is maintained at xi_top = xi_r + j_i down to MS_i;
    below it xi = xi_top * 0.5 [1 - cos(pi (T - Mf) / (MS_i - Mf))] (eq. 6-15).

Choices the thesis does not make (documented in docs/simulator.md):

- If MS_i lies above the temperature where the cosine stage would begin
  (a small peak, eq. 6-14 gives MS_i near e), the cosine stage starts at once
  from that temperature, MS_eff = min(MS_i, T_ii), so xi stays continuous.
- A heating phase that does not engage (the wire is reheated a little from
  the middle of a cooling branch) keeps the current loop and stage: on
  cooling again xi resumes the same branch (return-point memory).
- In the cosine stage xi only falls (xi = min(xi, branch)); in the increase
  stage it only rises. With this, a reversal in the middle of any branch
  leaves xi flat until a branch is met again: no jumps.
- xi is kept between the major heating curve and the major cooling curve
  (Ms, Mf), the envelope of all loops: MS_eff is never below Ms (so every
  cooling branch lies under the major cooling curve), and on cooling xi is
  never below the major heating curve.
"""

from __future__ import annotations

import math

from smarig.plant.params import WireParams

_PI = math.pi

# Cooling stages of the current loop.
INCREASE = 0
MAINTAIN = 1
DECREASE = 2


def cosine_fraction(x: float) -> float:
    """0.5 (1 - cos(pi x)) clipped to x in [0, 1]."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return 0.5 * (1.0 - math.cos(_PI * x))


def xi_heating(wire: WireParams, t_c: float) -> float:
    """Major heating curve xi_h(T), eq. 6-4."""
    return cosine_fraction((t_c - wire.as_c) / (wire.af_c - wire.as_c))


def xi_cooling_major(wire: WireParams, t_c: float) -> float:
    """Major cooling curve, eq. 6-5 (the upper envelope of every cooling branch)."""
    return cosine_fraction((t_c - wire.mf_c) / (wire.ms_c - wire.mf_c))


def _interp(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    if x <= xs[0]:
        return ys[0]
    for i in range(1, len(xs)):
        if x <= xs[i]:
            w = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + w * (ys[i] - ys[i - 1])
    return ys[-1]


def in_poly_range(wire: WireParams, t_peak_c: float) -> bool:
    """True when eqs. 6-10..6-13 apply to a loop peaking at ``t_peak_c``."""
    return _poly_nt(wire, t_peak_c) is not None


def _poly_nt(wire: WireParams, t_peak_c: float) -> float | None:
    """Normalised peak NT in [T_minors, T_minorf] of a loop peaking at ``t_peak_c``, or
    None outside that range (or when the wire has none)."""
    ts, tf = wire.t_minor_s_c, wire.t_minor_f_c
    if ts is None or tf is None or not ts <= t_peak_c <= tf:
        return None
    return (t_peak_c - ts) / (tf - ts)


def loop_ms(wire: WireParams, t_peak_c: float) -> float:
    """Martensite start MS_i (°C) of a loop whose heating peaked at ``t_peak_c``.

    Eq. 6-13 inside [T_minors, T_minorf], eq. 6-14 outside.
    """
    nt = _poly_nt(wire, t_peak_c)
    if nt is not None:
        m4, m3, m2, m1, m0 = wire.ms_poly
        nt_ms = (((m4 * nt + m3) * nt + m2) * nt + m1) * nt + m0
        return wire.ms_f_c + nt_ms * (wire.ms_s_c - wire.ms_f_c)
    return wire.q_c * xi_heating(wire, t_peak_c) + wire.e_c


def loop_increase(wire: WireParams, t_peak_c: float) -> tuple[float, float]:
    """Increase stage (j_i, T_i - T_ii in K) of a loop peaking at ``t_peak_c`` (eqs. 6-7, 6-8, 6-11)."""
    nt = _poly_nt(wire, t_peak_c)
    if nt is None:
        return 0.0, 0.0
    return (
        _interp(nt, wire.increase_nt, wire.increase_j),
        _interp(nt, wire.increase_nt, wire.increase_drop_k),
    )


class PhaseState:
    """Austenite fraction and loop memory of one wire (scalar, plain floats for speed).

    Parameters
    ----------
    wire : WireParams
    t_c : float, °C
        Initial temperature.
    xi : float
        Initial austenite fraction (clipped to the envelope at ``t_c``).
    """

    __slots__ = (
        "wire",
        "xi",
        "t_c",
        "engaged",
        "stage",
        "t_i",
        "xi_r",
        "j",
        "t_ii",
        "ms_eff",
        "xi_top",
        "_as",
        "_daf",
        "_mf",
    )

    def __init__(self, wire: WireParams, t_c: float, xi: float = 0.0) -> None:
        self.wire = wire
        self._as = wire.as_c
        self._daf = wire.af_c - wire.as_c
        self._mf = wire.mf_c
        lo, hi = xi_heating(wire, t_c), xi_cooling_major(wire, t_c)
        self.xi = min(max(xi, lo), hi)
        self.t_c = t_c
        self.engaged = False
        # Initial branch: the major cooling curve from the current fraction.
        self.stage = DECREASE
        self.t_i = t_c
        self.xi_r = self.xi
        self.j = 0.0
        self.t_ii = t_c
        self.ms_eff = wire.ms_c
        self.xi_top = self.xi if self.xi > 0.0 else 1.0

    # ------------------------------------------------------------------
    def _new_loop(self, t_peak: float, xi_peak: float) -> None:
        wire = self.wire
        ms = loop_ms(wire, t_peak)
        j, drop = loop_increase(wire, t_peak)
        j = min(j, 1.0 - xi_peak)
        self.t_i = t_peak
        self.xi_r = xi_peak
        self.j = j
        self.t_ii = t_peak - drop if (j > 0.0 and drop > 0.0) else t_peak
        self.xi_top = xi_peak + j
        self.ms_eff = max(min(ms, self.t_ii), wire.ms_c)
        self.stage = INCREASE if self.t_ii < t_peak else MAINTAIN

    def begin_cooling(self) -> None:
        """Start the loop of an engaged heating phase at the current point (T turns down here)."""
        if self.engaged:
            self._new_loop(self.t_c, self.xi)
            self.engaged = False

    def branch_fraction(self, t_new: float, heating: bool) -> float:
        """Fraction at ``t_new`` along the current heating or cosine cooling branch, no state change.

        The latent-heat trial step uses it: the increase and maintaining stages never
        lower xi on cooling, so only these two branches give a positive dxi/dT. Call
        :meth:`begin_cooling` first when the temperature turns down.
        """
        xi = self.xi
        x = (t_new - self._as) / self._daf
        xh = 0.0 if x <= 0.0 else (1.0 if x >= 1.0 else 0.5 * (1.0 - math.cos(_PI * x)))
        if heating:
            return xh if xh > xi else xi
        y = (t_new - self._mf) / (self.ms_eff - self._mf)
        tgt = (
            0.0
            if y <= 0.0
            else (self.xi_top if y >= 1.0 else self.xi_top * 0.5 * (1.0 - math.cos(_PI * y)))
        )
        v = tgt if tgt < xi else xi
        return xh if xh > v else v

    def update(self, t_new: float) -> float:
        """Move to temperature ``t_new`` (°C) and return the new austenite fraction."""
        t_old = self.t_c
        xi = self.xi
        x = (t_new - self._as) / self._daf
        xh = 0.0 if x <= 0.0 else (1.0 if x >= 1.0 else 0.5 * (1.0 - math.cos(_PI * x)))
        if t_new > t_old:
            if xh > xi:
                xi = xh
                self.engaged = True
        elif t_new < t_old:
            if self.engaged:
                self._new_loop(t_old, xi)
                self.engaged = False
            stage = self.stage
            if stage == INCREASE:
                if t_new > self.t_ii:
                    target = self.xi_r + self.j * (self.t_i - t_new) / (self.t_i - self.t_ii)
                    if target > xi:
                        xi = target
                else:
                    stage = MAINTAIN
                    if self.xi_top > xi:
                        xi = self.xi_top
            if stage == MAINTAIN and t_new < self.ms_eff:
                stage = DECREASE
            if stage == DECREASE:
                y = (t_new - self._mf) / (self.ms_eff - self._mf)
                target = (
                    0.0
                    if y <= 0.0
                    else (
                        self.xi_top if y >= 1.0 else self.xi_top * 0.5 * (1.0 - math.cos(_PI * y))
                    )
                )
                if target < xi:
                    xi = target
            self.stage = stage
            if xi < xh:
                xi = xh
        self.t_c = t_new
        self.xi = xi
        return xi

    @property
    def cooling_ms_c(self) -> float:
        """Martensite start (°C) of the current loop's cooling branch."""
        return self.ms_eff
