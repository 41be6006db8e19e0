"""Vectorised form of the wire model: many independent wires (or parameter sets) stepped at once.

Same equations and the same step rules as :class:`smarig.plant.rig.WireSim`
(thermal balance with latent heat, modified Liang-Rogers kinetics, R(T, xi)),
written with numpy over arrays of wires; the tests hold the two to agreement.
Each wire here works alone against its own bias spring (a one-wire rig), so
``displacement_mm`` is that wire's output. Use it for sweeps and parameter
fitting; use :class:`~smarig.plant.Rig` for the two-wire bench with sensors.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from smarig.errors import PlantError
from smarig.plant.kinetics import DECREASE, INCREASE, MAINTAIN, loop_increase, loop_ms
from smarig.plant.params import PRESETS, RIG_PRESETS, RigParams, WireParams, preset
from smarig.plant.rig import MAX_REFINE


def _cosfrac(x: np.ndarray) -> np.ndarray:
    """0.5 (1 - cos(pi x)) with x clipped to [0, 1] (in place on ``x``)."""
    np.maximum(x, 0.0, out=x)
    np.minimum(x, 1.0, out=x)
    x *= np.pi
    np.cos(x, out=x)
    x *= -0.5
    x += 0.5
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
        State per wire (°C, austenite fraction, tap-to-tap ohm).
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
        self._area = np.array([w.surface_m2 for w in self.wires])
        self._cap = np.array([w.heat_capacity_j_k for w in self.wires])
        self._lm = np.array([w.latent_heat_j_kg * w.mass_kg for w in self.wires])
        self._rm, self._sm = arr("r_m_ohm"), arr("r_m_slope_ohm_k")
        self._ra, self._sa = arr("r_a_ohm"), arr("r_a_slope_ohm_k")
        self._rref = arr("r_ref_c")
        self._rlead = arr("r_lead_ohm")
        self._as = arr("as_c")
        self._daf = arr("af_c") - self._as
        self._mf = arr("mf_c")
        self._dms = arr("ms_c") - self._mf
        # mechanics (one wire against its spring)
        self._stroke = arr("stroke_m")
        self._len = arr("length_m")
        self._am, self._aa = arr("alpha_m_per_k"), arr("alpha_a_per_k")
        la = self._len / np.array([w.area_m2 for w in self.wires])
        self._c0 = la / arr("youngs_m_pa")
        self._cd = la * (1.0 / arr("youngs_a_pa") - 1.0 / arr("youngs_m_pa"))
        self._rs = params.r_shunt_ohm + params.r_ds_on_ohm + params.r_series_ohm
        self._ha0 = self._h0 * self._area
        self._has = self._hs * self._area
        self._hamin = 0.5 * self._ha0
        self._inv_cap = 1.0 / self._cap
        self._inv_daf = 1.0 / self._daf
        self._any_latent = bool(np.any(self._lm > 0.0))
        self.t_s = 0.0
        # state
        t0 = self._amb.copy()
        xi0 = arr("xi0")
        lo = _cosfrac((t0 - self._as) / self._daf)
        hi = _cosfrac((t0 - self._mf) / self._dms)
        self.temperature_c = t0
        self.xi = np.minimum(np.maximum(xi0, lo), hi)
        self._engaged = np.zeros(n, dtype=bool)
        self._stage = np.full(n, DECREASE, dtype=np.int8)
        self._t_i = t0.copy()
        self._xi_r = self.xi.copy()
        self._j = np.zeros(n)
        self._t_ii = t0.copy()
        self._ms_eff = arr("ms_c")
        self._inv_dmsf = 1.0 / (self._ms_eff - self._mf)
        self._inv_span = np.zeros(n)
        self._xi_top = np.where(self.xi > 0.0, self.xi, 1.0)
        self.r_ohm = self._resistance(self.temperature_c, self.xi)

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
        wires = [replace(base, **{k: float(v[i]) for k, v in cols.items()}) for i in range(n)]
        return cls(wires, params if params is not None else RIG_PRESETS[name])

    # ------------------------------------------------------------------
    def _resistance(self, t: np.ndarray, xi: np.ndarray) -> np.ndarray:
        d = t - self._rref
        r_m = self._rm + self._sm * d
        return r_m + xi * (self._ra + self._sa * d - r_m)

    def _reversals(self, cooling: np.ndarray) -> None:
        """Start a new loop at the current (T, xi) for wires that turn from engaged heating to cooling."""
        rev = np.nonzero(cooling & self._engaged)[0]
        for k in rev:
            w = self.wires[k]
            t_peak = float(self.temperature_c[k])
            xi_peak = float(self.xi[k])
            ms = loop_ms(w, t_peak)
            j, drop = loop_increase(w, t_peak)
            j = min(j, 1.0 - xi_peak)
            t_ii = t_peak - drop if (j > 0.0 and drop > 0.0) else t_peak
            ms_eff = max(min(ms, t_ii), w.ms_c)
            self._t_i[k] = t_peak
            self._xi_r[k] = xi_peak
            self._j[k] = j
            self._t_ii[k] = t_ii
            self._xi_top[k] = xi_peak + j
            self._ms_eff[k] = ms_eff
            self._inv_dmsf[k] = 1.0 / (ms_eff - w.mf_c)
            self._inv_span[k] = 1.0 / (t_peak - t_ii) if t_peak > t_ii else 0.0
            self._stage[k] = INCREASE if t_ii < t_peak else MAINTAIN
            self._engaged[k] = False

    def _kinetics(
        self, t_new: np.ndarray, heating: np.ndarray, cooling: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(xi, stage, engaged) at ``t_new`` without committing (see smarig.plant.kinetics)."""
        xi = self.xi
        xh = _cosfrac((t_new - self._as) * self._inv_daf)
        up = heating & (xh > xi)
        engaged = self._engaged | up
        stage = self._stage
        xc = xi
        inc = cooling & (stage == INCREASE)
        if np.count_nonzero(inc):
            above = t_new > self._t_ii
            tgt_inc = self._xi_r + self._j * (self._t_i - t_new) * self._inv_span
            xc = np.where(inc & above, np.maximum(xi, tgt_inc), xi)
            to_maint = inc & ~above
            xc = np.where(to_maint, np.maximum(xc, self._xi_top), xc)
            stage = np.where(to_maint, MAINTAIN, stage).astype(np.int8)
        to_dec = cooling & (stage == MAINTAIN) & (t_new < self._ms_eff)
        if np.count_nonzero(to_dec):
            stage = np.where(to_dec, DECREASE, stage).astype(np.int8)
        dec = cooling & (stage == DECREASE)
        tgt = _cosfrac((t_new - self._mf) * self._inv_dmsf)
        tgt *= self._xi_top
        xc = np.where(dec, np.minimum(xc, tgt), xc)
        np.maximum(xc, xh, out=xc)
        out = np.where(up, xh, np.where(cooling, xc, xi))
        return out, stage, engaged

    def _branch(
        self, tt: np.ndarray, xi0: np.ndarray, heating: np.ndarray, cooling: np.ndarray
    ) -> np.ndarray:
        """Fraction at temperatures ``tt`` along each wire's current branch (no state change)."""
        xh = _cosfrac((tt - self._as) * self._inv_daf)
        tgt = _cosfrac((tt - self._mf) * self._inv_dmsf)
        tgt *= self._xi_top
        np.minimum(tgt, xi0, out=tgt)
        np.maximum(tgt, xh, out=tgt)
        np.maximum(xh, xi0, out=xh)
        return np.where(heating, xh, np.where(cooling, tgt, xi0))

    def _enthalpy_root(
        self, t: np.ndarray, t1: np.ndarray, e: np.ndarray, heating: np.ndarray, cooling: np.ndarray
    ) -> np.ndarray:
        """Vectorised twin of :func:`smarig.plant.rig._enthalpy_root` (same iterations).

        Solves ``cap (T1 - t) + lm (xi(T1) - xi) = e`` per wire: the secant
        heat capacity over the trial step is the first guess for every wire;
        only the wires whose energy residual then exceeds the tolerance (a
        branch that bends or starts inside the step) are refined by Illinois
        regula falsi between ``t`` and the trial ``t1``. The candidates are
        gathered once and every later operation runs on that subset.
        """
        xi0 = self.xi
        cap, lm = self._cap, self._lm
        dx = self._branch(t1, xi0, heating, cooling) - xi0
        span = t1 - t
        sl = np.divide(dx, span, out=np.zeros_like(dx), where=(dx > 0.0) & (span != 0.0))
        c = t + e / (cap + lm * sl)
        tol = 1e-4 * (np.abs(e) + 1e-12)
        g1 = cap * span + lm * dx - e
        cand = (np.abs(g1) > tol) & (e != 0.0) & ((g1 > 0.0) == (e > 0.0))
        if not np.count_nonzero(cand):
            return c
        idx = np.flatnonzero(cand)
        tt0, ee, xx0 = t[idx], e[idx], xi0[idx]
        capi, lmi, toli = cap[idx], lm[idx], tol[idx]
        hi, co = heating[idx], cooling[idx]
        p_as, p_ida = self._as[idx], self._inv_daf[idx]
        p_mf, p_idm, p_top = self._mf[idx], self._inv_dmsf[idx], self._xi_top[idx]

        def residual(x: np.ndarray) -> np.ndarray:
            xh = _cosfrac((x - p_as) * p_ida)
            tgt = _cosfrac((x - p_mf) * p_idm)
            tgt *= p_top
            np.minimum(tgt, xx0, out=tgt)
            np.maximum(tgt, xh, out=tgt)
            np.maximum(xh, xx0, out=xh)
            xs = np.where(hi, xh, np.where(co, tgt, xx0))
            return capi * (x - tt0) + lmi * (xs - xx0) - ee

        x = c[idx]
        g = residual(x)
        live = np.abs(g) > toli
        if not np.count_nonzero(live):
            return c
        a, ga = tt0, -ee
        b, gb = t1[idx], g1[idx]
        side = np.zeros(idx.size, dtype=np.int8)
        with np.errstate(divide="ignore", invalid="ignore"):
            for it in range(MAX_REFINE):
                mb = (g > 0.0) == (gb > 0.0)
                if it:
                    ga = np.where(mb & (side == -1), ga * 0.5, ga)
                    gb = np.where(~mb & (side == 1), gb * 0.5, gb)
                b = np.where(mb, x, b)
                gb = np.where(mb, g, gb)
                a = np.where(mb, a, x)
                ga = np.where(mb, ga, g)
                side = np.where(mb, -1, 1).astype(np.int8)
                x = np.where(live, (a * gb - b * ga) / (gb - ga), x)
                if it == MAX_REFINE - 1:
                    break  # the residual of the last iterate is not needed
                g = residual(x)
                live &= ~((np.abs(g) <= toli) | (np.abs(b - a) < 1e-9))
                if not np.count_nonzero(live):
                    break
        c[idx] = x
        return c

    def step(self, dt_s: float, duties: np.ndarray | Sequence[float]) -> None:
        """Advance every wire ``dt_s`` seconds at its MOSFET on-fraction ``duties[k]`` in [0, 1]."""
        if not (dt_s > 0.0 and np.isfinite(dt_s)):
            raise PlantError(
                f"BatchWires.step: dt_s: expected a positive finite time in s, got {dt_s!r}"
            )
        d = np.asarray(duties, dtype=float)
        if d.shape != (self.n,):
            raise PlantError(f"BatchWires.step: duties: expected shape ({self.n},), got {d.shape}")
        if np.isnan(d).any():
            raise PlantError("BatchWires.step: duties: expected numbers in [0, 1], got nan")
        d = np.clip(d, 0.0, 1.0)
        sub = self.params.max_substep_s
        n = 1 if dt_s <= sub else int(np.ceil(dt_s / sub))
        h = dt_s / n
        v = self.params.supply_v
        hd = h * d
        for _ in range(n):
            t = self.temperature_c
            r = self.r_ohm
            i = v / (r + self._rs)
            dtk = t - self._amb
            ha = np.maximum(self._ha0 + self._has * dtk, self._hamin)
            ha *= dtk
            ha *= h
            e = hd * i * i * (r - self._rlead)
            e -= ha
            heating = e > 0.0
            cooling = e < 0.0
            if np.count_nonzero(cooling & self._engaged):
                self._reversals(cooling)
            t1 = t + e * self._inv_cap
            if self._any_latent:
                t1 = self._enthalpy_root(t, t1, e, heating, cooling)
            xi1, stage, engaged = self._kinetics(t1, heating, cooling)
            self.xi = xi1
            self._stage = stage
            self._engaged = engaged
            self.temperature_c = t1
            self.r_ohm = self._resistance(t1, xi1)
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
