"""Vectorised form of the wire model: many independent wires (or parameter sets) stepped at once.

Same equations and the same step rules as :class:`smarig.plant.rig.WireSim`
(thermal balance with latent heat, modified Liang-Rogers kinetics, R(T, xi)),
written with numpy over arrays of wires, in the same floating-point order as
the scalar kernel; the tests hold the two to agreement.
Each wire here works alone against its own bias spring (a one-wire rig), so
``displacement_mm`` is that wire's output. Use it for sweeps and parameter
fitting; use :class:`~smarig.plant.Rig` for the two-wire bench with sensors.

How a step is organised (for speed): the heat balance and the trial
temperature are computed for every wire; the wires whose phase branch is flat
over the step (heating below As or fully austenitic; cooling fully
martensitic or above the top of their cooling cosine) move without latent
heat, as the scalar kernel finds them to (it differs only near thermal
equilibrium, by refining a flat branch on rounding noise: ~1e-13 K). Only the
others (typically a fifth of a sweep) are gathered once and go through the
latent-heat solve and the kinetics.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from smarig.errors import PlantError
from smarig.plant.kinetics import DECREASE, INCREASE, MAINTAIN, loop_increase, loop_ms
from smarig.plant.params import PRESETS, RIG_PRESETS, RigParams, WireParams, preset
from smarig.plant.rig import MAX_REFINE

# Rows of the per-wire parameter matrix ``BatchWires._p``: constants and the
# current loop of the kinetics (_DMS, _HTOP, _TOP, _MSE, _TI.._CTH), which
# changes only at a reversal.
# _AS, _MF / _DAF, _DMS / _HALF, _HTOP are adjacent so that both branch
# cosines are evaluated at once; _HTOP is 0.5 xi_top. The rows from _TI on are
# not gathered with the others (_NSUB): the increase stage (_TI.._TII) is rare
# and _CTH, the cooling-flat threshold (_cool_threshold, +inf in an increase
# stage), is only read over all wires.
_AS, _MF, _DAF, _DMS, _HALF, _HTOP, _CAP, _LM, _TOP, _MSE, _TI, _XIR, _J, _TII, _CTH = range(15)
_NROWS, _NSUB = 15, 10

# 0-d constants: a ufunc takes them faster than Python floats (same float64 values).
_ZERO, _ONE, _HALF0, _PI = np.array(0.0), np.array(1.0), np.array(0.5), np.array(np.pi)
_TOL_ABS, _TOL_REL, _BRACKET_MIN = np.array(1e-12), np.array(1e-4), np.array(1e-9)
# Written into the rows (_MF, _HTOP) of the gathered wires that heat: their
# cooling target becomes (1 - cos(pi)) * inf = +inf (see BatchWires._parts).
_HEATING_FILL = np.array([[-np.inf], [np.inf]])
_MF_HTOP = slice(_MF, _HTOP + 1, _HTOP - _MF)


def _cool_threshold(ms_eff: np.ndarray | float) -> np.ndarray | float:
    """A temperature from which (T - Mf) / (MS_i - Mf) >= 1 holds after rounding (1e-9 K margin)."""
    return ms_eff + 1e-9 * (1.0 + np.abs(ms_eff))


def _cosfrac(x: np.ndarray) -> np.ndarray:
    """0.5 (1 - cos(pi x)) with x clipped to [0, 1], in place on ``x``.

    Same operations in the same order as :func:`smarig.plant.kinetics.cosine_fraction`
    (at the clipped ends it gives exactly 0 and 1).
    """
    _one_minus_cos(x)
    x *= 0.5
    return x


def _one_minus_cos(x: np.ndarray) -> np.ndarray:
    """1 - cos(pi x) with x clipped to [0, 1], in place (:func:`_cosfrac` without the halving)."""
    np.maximum(x, _ZERO, out=x)
    np.minimum(x, _ONE, out=x)
    x *= _PI
    np.cos(x, out=x)
    np.subtract(_ONE, x, out=x)
    return x


class BatchWires:
    """N independent wires, each in its own circuit against its own spring.

    Parameters
    ----------
    wires : sequence of WireParams
        One per wire (any mix of parameter sets).
    params : RigParams, optional
        Circuit and spring constants shared by all (default: ``RIG_PRESETS`` of
        the first wire's name, else ``RigParams()``).

    Attributes
    ----------
    t_s : float, s
    temperature_c, xi, r_ohm : ndarray (n,)
        State per wire (°C, austenite fraction, tap-to-tap ohm). Each step
        binds new arrays (arrays read before a step keep their values).
    """

    def __init__(self, wires: Sequence[WireParams], params: RigParams | None = None) -> None:
        if len(wires) == 0:
            raise PlantError("BatchWires: expected at least one WireParams, got none")
        self.wires = tuple(wires)
        if params is None:
            params = RIG_PRESETS.get(self.wires[0].name, RigParams())
        self.params = params
        n = len(self.wires)
        self.n = n

        def arr(key: str) -> np.ndarray:
            return np.array([getattr(w, key) for w in self.wires], dtype=float)

        self._amb = arr("ambient_c")
        self._h0 = arr("h0_w_m2k")
        self._hs = arr("h_slope_w_m2k2")
        self._hmin = 0.5 * self._h0
        self._area = np.array([w.surface_m2 for w in self.wires])
        self._rm, self._sm = arr("r_m_ohm"), arr("r_m_slope_ohm_k")
        self._ra, self._sa = arr("r_a_ohm"), arr("r_a_slope_ohm_k")
        self._rref = arr("r_ref_c")
        self._rlead = arr("r_lead_ohm")
        self._ms = arr("ms_c")
        # mechanics (one wire against its spring)
        self._stroke = arr("stroke_m")
        self._len = arr("length_m")
        self._am, self._aa = arr("alpha_m_per_k"), arr("alpha_a_per_k")
        la = self._len / np.array([w.area_m2 for w in self.wires])
        self._c0 = la / arr("youngs_m_pa")
        self._cd = la * (1.0 / arr("youngs_a_pa") - 1.0 / arr("youngs_m_pa"))
        self._rs = params.r_shunt_ohm + params.r_ds_on_ohm + params.r_series_ohm
        self._v = np.array(params.supply_v)
        self.t_s = 0.0
        # state
        t0 = self._amb.copy()
        xi0 = arr("xi0")
        as_ = arr("as_c")
        daf = arr("af_c") - as_
        mf = arr("mf_c")
        lo = _cosfrac((t0 - as_) / daf)
        hi = _cosfrac((t0 - mf) / (self._ms - mf))
        xi = np.minimum(np.maximum(xi0, lo), hi)
        self.temperature_c = t0
        self.xi = xi
        # Per-wire parameters gathered together for the transforming subset:
        # one row per quantity (see _AS ... _DMS); the loop rows start as the
        # scalar PhaseState's initial branch (the major cooling curve from xi).
        p = np.empty((_NROWS, n))
        p[_AS], p[_DAF], p[_MF] = as_, daf, mf
        p[_CAP] = [w.heat_capacity_j_k for w in self.wires]
        p[_LM] = [w.latent_heat_j_kg * w.mass_kg for w in self.wires]
        p[_TI] = t0
        p[_XIR] = xi
        p[_J] = 0.0
        p[_TII] = t0
        p[_TOP] = np.where(xi > 0.0, xi, 1.0)
        p[_HALF] = 0.5
        p[_HTOP] = 0.5 * p[_TOP]
        p[_MSE] = self._ms
        p[_DMS] = self._ms - mf
        p[_CTH] = _cool_threshold(self._ms)
        self._p = p
        self._engaged = np.zeros(n, dtype=bool)
        self._stage = np.full(n, DECREASE, dtype=np.int8)
        # The flat-branch shortcut for cooling relies on xi >= xi_h(T). Here
        # xi >= lo, since WireParams holds ms_c <= as_c (so the major cooling
        # curve is 1 wherever the heating curve is above 0), and every step
        # keeps it (xi = max(..., xi_h(T1)) on both branches).
        self.r_ohm = self._resistance(t0, xi)

    @classmethod
    def from_preset(
        cls, name: str, n: int, params: RigParams | None = None, **overrides: Any
    ) -> BatchWires:
        """``n`` copies of preset ``name``; each override is a scalar or a length-``n`` sequence.

        Example: ``BatchWires.from_preset("sma1", 50, ambient_c=np.linspace(15, 35, 50))``.
        """
        if name not in PRESETS:
            raise PlantError(
                f"BatchWires.from_preset: expected one of {sorted(PRESETS)}, got {name!r}"
            )
        base = preset(name)
        cols: dict[str, np.ndarray] = {}
        for key, value in overrides.items():
            a = np.asarray(value, dtype=float)
            if a.ndim == 0:
                a = np.full(n, float(a))
            if a.shape != (n,):
                raise PlantError(
                    f"BatchWires.from_preset: {key}: expected a scalar or {n} values, got shape {a.shape}"
                )
            cols[key] = a
        wires = [replace(base, **{k: float(v[i]) for k, v in cols.items()})  # type: ignore[arg-type]
                 for i in range(n)]  # numeric WireParams fields; replace() rejects unknown names
        return cls(wires, params if params is not None else RIG_PRESETS[name])

    # ------------------------------------------------------------------
    def _resistance(self, t: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """xi (R_a + s_a d) + (1 - xi) (R_m + s_m d), d = T - T_ref (the scalar kernel's order)."""
        d = t - self._rref
        r_a = self._sa * d
        r_a += self._ra
        r_a *= xi
        r_m = self._sm * d
        r_m += self._rm
        r_m *= np.subtract(_ONE, xi)
        r_a += r_m
        return r_a

    def _reversals(self, rev: np.ndarray) -> None:
        """Start a new loop at the current (T, xi) for the wires ``rev`` (engaged heating turned to cooling)."""
        p = self._p
        temps = self.temperature_c[rev].tolist()
        xis = self.xi[rev].tolist()
        cols = []
        for k, t_peak, xi_peak in zip(rev.tolist(), temps, xis, strict=True):
            w = self.wires[k]
            ms = loop_ms(w, t_peak)
            j, drop = loop_increase(w, t_peak)
            j = min(j, 1.0 - xi_peak)
            t_ii = t_peak - drop if (j > 0.0 and drop > 0.0) else t_peak
            ms_eff = max(min(ms, t_ii), w.ms_c)
            cols.append((t_peak, xi_peak, j, t_ii, xi_peak + j, ms_eff))
        loop = np.array(cols).T
        p[_TI, rev], p[_XIR, rev], p[_J, rev], p[_TII, rev] = loop[0], loop[1], loop[2], loop[3]
        p[_TOP, rev], p[_MSE, rev] = loop[4], loop[5]
        ms_eff = p[_MSE, rev]
        p[_DMS, rev] = ms_eff - p[_MF, rev]
        p[_HTOP, rev] = 0.5 * p[_TOP, rev]
        inc = p[_TII, rev] < p[_TI, rev]
        p[_CTH, rev] = np.where(inc, np.inf, _cool_threshold(ms_eff))
        self._stage[rev] = np.where(inc, INCREASE, MAINTAIN)
        self._engaged[rev] = False

    @staticmethod
    def _parts(x: np.ndarray, sub: np.ndarray) -> np.ndarray:
        """Both branch cosines at ``x`` for the gathered wires ``sub`` (rows of ``_p``), shape (2, m).

        Row 0 is xi_h(x); row 1 the cooling target xi_top * cosfrac((x - Mf) / (MS_i - Mf)).
        The caller sets Mf to -inf and 0.5 xi_top to +inf for the wires that
        heat, which makes their row 1 +inf, so that ``max(min(row 1, xi0), row 0)``
        is PhaseState.branch_fraction for every wire.
        """
        q = x - sub[_AS : _MF + 1]
        q /= sub[_DAF : _DMS + 1]
        _one_minus_cos(q)
        q *= sub[_HALF : _HTOP + 1]  # 0.5 (1 - cos) and (0.5 xi_top) (1 - cos): exact halvings
        return q

    @staticmethod
    def _branch(q: np.ndarray, xi0: np.ndarray) -> np.ndarray:
        """Fraction on the current branch from :meth:`_parts` (no state change)."""
        out = np.minimum(q[1], xi0)
        np.maximum(out, q[0], out=out)
        return out

    def _enthalpy_root(
        self, sub: np.ndarray, t: np.ndarray, t1: np.ndarray, e: np.ndarray, xi0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised twin of :func:`smarig.plant.rig._enthalpy_root` (same iterations, same order).

        Runs on the gathered wires (rows ``sub`` of ``_p``; all of them move
        this step). Solves ``cap (T1 - t) + lm (xi(T1) - xi) = e`` per wire:
        the secant heat capacity over the trial step is the first guess; the
        wires whose energy residual there and at the trial step exceed the
        tolerance (a branch that bends or starts inside the step; on cooling,
        where the scalar kernel's guess is the trial step, nearly all) are
        refined by Illinois regula falsi between ``t`` and ``t1``, under a
        mask. Returns the root and :meth:`_parts` at it, for the kinetics.

        Sign tests of the scalar kernel, ``(u > 0) == (v > 0)``, are written
        ``u v > 0``: the same wherever they decide anything (both factors are
        then at least the tolerance, ~1e-16 J, in size, so the product neither
        is zero nor underflows).
        """
        cap, lm = sub[_CAP], sub[_LM]
        q1 = self._parts(t1, sub)
        dx = self._branch(q1, xi0)
        dx -= xi0
        span = t1 - t
        g1 = cap * span
        g1 += lm * dx
        g1 -= e
        tol = np.abs(e)
        tol += _TOL_ABS
        tol *= _TOL_REL
        cand = np.abs(g1) > tol
        cand &= (g1 * e) > _ZERO
        cand &= lm > _ZERO  # the scalar kernel solves nothing without latent heat
        # dx / span where dx > 0, else 0 (a signed zero adds nothing to cap);
        # where dx <= 0 (every cooling wire) the guess is the trial step itself
        sl = np.maximum(dx, _ZERO)
        secant = np.count_nonzero(sl)
        if secant:
            sl /= span
            sl *= lm
            sl += cap
            c = e / sl
            c += t
            q = self._parts(c, sub)
        else:
            c, q = t1, q1
        if not np.count_nonzero(cand):
            return c, q

        def residual(x: np.ndarray, q: np.ndarray) -> np.ndarray:
            g = x - t
            g *= cap
            xs = self._branch(q, xi0)
            xs -= xi0
            xs *= lm
            g += xs
            g -= e
            return g

        g = residual(c, q) if secant else g1  # at c = t1 the residual is g1, in the same order
        live = np.abs(g) > tol
        live &= cand
        if not np.count_nonzero(live):
            return c, q
        x = c
        a, ga = t, -e  # at T = t the branch gives xi0
        b, gb = t1, g1
        side: np.ndarray | bool | None = None  # None before the first move, True: all replaced b
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for it in range(MAX_REFINE):
                if it == 0 and not secant:
                    # g is g1 = gb: every live wire replaces b by x (= t1, so b, gb stay)
                    side = True
                else:
                    mb = (g * gb) > _ZERO
                    if side is True:
                        ga = np.where(mb, ga * _HALF0, ga)
                    elif side is not None:
                        ga = np.where(mb & side, ga * _HALF0, ga)
                        gb = np.where(mb | side, gb, gb * _HALF0)
                    b = np.where(mb, x, b)
                    gb = np.where(mb, g, gb)
                    a = np.where(mb, a, x)
                    ga = np.where(mb, ga, g)
                    side = mb  # True: the last move replaced b (side -1 of the scalar kernel)
                xn = a * gb
                xn -= b * ga
                xn /= gb - ga
                x = np.where(live, xn, x)
                if it == MAX_REFINE - 1:
                    break  # the residual of the last iterate is not needed
                q = self._parts(x, sub)
                g = residual(x, q)
                live &= np.abs(g) > tol
                live &= np.abs(b - a) >= _BRACKET_MIN
                if not np.count_nonzero(live):
                    return x, q
        return x, self._parts(x, sub)

    def _kinetics(
        self,
        sub: np.ndarray,
        t: np.ndarray,
        t_new: np.ndarray,
        xi: np.ndarray,
        q: np.ndarray,
        stage: np.ndarray,
        idx: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """PhaseState.update from ``t`` to ``t_new`` on the gathered wires: (xi, engaged now).

        ``q`` is :meth:`_parts` at ``t_new`` (its cooling row is +inf for the
        wires that heat, so the cooling rules leave them alone and the final ``max(xi, xi_h)`` is their heating
        rule); ``stage`` is updated in place
        (``idx``: the wires' indices, for the rows of ``_p`` a stage change moves).
        """
        xh, tg = q[0], q[1]
        up = t_new > t
        up &= xh > xi
        cooling = t_new < t
        xc = xi
        inc = stage == INCREASE
        inc &= cooling
        if np.count_nonzero(inc):
            xc = xi.copy()
            p = self._p
            t_i, t_ii = p[_TI, idx], p[_TII, idx]
            above = t_new > t_ii
            k = np.flatnonzero(inc & above)
            if k.size:
                tgt = p[_XIR, idx[k]] + p[_J, idx[k]] * (t_i[k] - t_new[k]) / (t_i[k] - t_ii[k])
                xc[k] = np.maximum(xc[k], tgt)
            to_maint = inc & ~above
            xc[to_maint] = np.maximum(xc[to_maint], sub[_TOP][to_maint])
            stage[to_maint] = MAINTAIN
            self._p[_CTH, idx[to_maint]] = _cool_threshold(sub[_MSE][to_maint])
        to_dec = t_new < sub[_MSE]
        to_dec &= cooling
        to_dec &= stage == MAINTAIN
        stage[to_dec] = DECREASE
        xc = np.where(stage == DECREASE, np.minimum(xc, tg), xc)
        np.maximum(xc, xh, out=xc)
        still = t_new == t
        if np.count_nonzero(still):
            np.copyto(xc, xi, where=still)
        return xc, up

    def _substep(self, h: float, d: np.ndarray) -> None:
        t = self.temperature_c
        r = self.r_ohm
        xi = self.xi
        p = self._p
        # heat of the step, in the scalar kernel's order:
        # e = h (d i^2 (R - R_lead) - max(h0 + hs dT, hmin) A dT)
        dtk = t - self._amb
        loss = self._hs * dtk
        loss += self._h0
        np.maximum(loss, self._hmin, out=loss)
        loss *= self._area
        loss *= dtk
        i = r + self._rs
        np.divide(self._v, i, out=i)
        e = d * i
        e *= i
        e *= r - self._rlead
        e -= loss
        e *= h
        t1 = e / p[_CAP]
        t1 += t
        cooling = t1 < t
        rev = cooling & self._engaged
        if np.count_nonzero(rev):
            self._reversals(rev.nonzero()[0])
        # Wires whose branch is flat over [t, t1] (the scalar kernel's root is
        # then t1 and xi does not change): heating at or below As or with
        # xi = 1; cooling with xi = 0 or above the top of its cooling cosine
        # (target xi_top >= xi there), unless in an increase stage. Cooling
        # also needs xi >= xi_h(t) >= xi_h(t1), true after any step.
        act = np.maximum(t, p[_AS])
        act = t1 > act  # heating (t1 > t) above As
        act &= xi < _ONE
        flat_c = t1 >= p[_CTH]  # +inf in an increase stage (where xi > 0)
        flat_c &= p[_TOP] >= xi
        flat_c |= xi <= _ZERO
        stage = self._stage
        act |= np.greater(cooling, flat_c)
        # No flat wire changes stage: an increase stage is always solved, and a
        # maintaining one has xi = xi_top > 0 (the loop began at an engaged
        # peak), so it is flat only above _CTH > MS_i, where it stays.
        xi_new = xi.copy()
        idx = act.nonzero()[0]
        if idx.size:
            sub = p[:_NSUB].take(idx, axis=1)
            ts, t1s, es, xs = t[idx], t1[idx], e[idx], xi[idx]
            st = stage[idx]
            np.copyto(sub[_MF_HTOP], _HEATING_FILL, where=t1s > ts)  # see _parts
            tf, q = self._enthalpy_root(sub, ts, t1s, es, xs)
            xn, up = self._kinetics(sub, ts, tf, xs, q, st, idx)
            t1[idx] = tf
            xi_new[idx] = xn
            stage[idx] = st
            self._engaged[idx] |= up
        self.temperature_c = t1
        self.xi = xi_new
        self.r_ohm = self._resistance(t1, xi_new)

    def step(self, dt_s: float, duties: np.ndarray | Sequence[float]) -> None:
        """Advance every wire ``dt_s`` seconds at its MOSFET on-fraction ``duties[k]`` in [0, 1]."""
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise PlantError(
                f"BatchWires.step: dt_s: expected a positive finite time in s, got {dt_s!r}"
            )
        d = np.asarray(duties, dtype=float)
        if d.shape != (self.n,):
            raise PlantError(f"BatchWires.step: duties: expected shape ({self.n},), got {d.shape}")
        d = np.minimum(np.maximum(d, _ZERO), _ONE)  # nan passes through both
        if math.isnan(np.add.reduce(d)):
            raise PlantError("BatchWires.step: duties: expected numbers in [0, 1], got nan")
        sub = self.params.max_substep_s
        n = 1 if dt_s <= sub else int(np.ceil(dt_s / sub))
        h = dt_s / n
        for _ in range(n):
            self._substep(h, d)
        self.t_s += dt_s

    # ------------------------------------------------------------------
    @property
    def displacement_mm(self) -> np.ndarray:
        """Output displacement of each one-wire rig, mm (contraction positive)."""
        xi = self.xi
        alpha = self._am * (1.0 - xi) + self._aa * xi
        u = self._stroke * xi - self._len * alpha * (self.temperature_c - self._amb)
        f0, k = self.params.pretension_n, self.params.spring_n_per_m
        d = (u - f0 * self._cd * xi) / (1.0 + k * (self._c0 + self._cd * xi))
        return d * 1e3

    @property
    def force_n(self) -> np.ndarray:
        """Spring force of each one-wire rig, N."""
        return self.params.pretension_n + self.params.spring_n_per_m * self.displacement_mm * 1e-3
