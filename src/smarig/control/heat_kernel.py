"""The heat budget's per-frame estimate of one wire, compiled.

:meth:`smarig.control.heat_budget.HeatSupervisor.update` runs, for every wire
of every frame, the heating power at the frame's duty and resistance
(:meth:`~smarig.control.heat_budget.HeatLimits.power_w`), the estimate's step
over the frame's interval (:meth:`~smarig.control.heat_budget.HeatLimits.advance_c`,
or :meth:`~smarig.control.heat_budget.HeatLimits.advance_latent` where the
latent heat is counted) and the one-interval look-ahead. :func:`wire_update`
is those operations, in the same order, in a numba-compiled function
(``@njit(cache=True)``, numba's default error model: a division by zero
raises as in Python), and :func:`supervise` runs it for every wire of a frame
in one call; in Python they were about a sixth of a frame's host time.

Without numba (not installed, or ``SMARIG_NO_NUMBA=1``, as for
:mod:`smarig.plant.kernel`) the same source runs as plain Python.
``wire_update.py_func`` is the plain-Python form of the compiled function:
tests/safety/test_heat_budget.py holds the two, and the supervisor against
:meth:`~smarig.control.heat_budget.HeatLimits.step_c`, to the last bit.

This module imports numba (through :mod:`smarig.plant.kernel`): the
supervisor imports it when it is built, not when the runner is imported.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smarig.control import heat_budget as _hb
from smarig.plant import kernel as _pk

__all__ = ["COMPILED", "K_ON", "NK", "entry_point", "supervise", "supervise3", "wire_update"]

COMPILED = _pk.COMPILED

if COMPILED:
    import numba

    def _jit(f: Any) -> Any:
        return numba.njit(cache=True)(f)

else:

    def _jit(f: Any) -> Any:
        f.py_func = f  # the same attribute as a dispatcher's
        return f


_SUBSTEP_S = 0.05  # as smarig.control.heat_budget._SUBSTEP_S (checked there)
_DUTY_TOP = 255.0  # PWM_MAX as a float (checked there)


# HeatLimits.advance_latent's step, compiled from its one source
_advance_latent = _jit(_hb.latent_steps)


@_jit
def wire_update(t_c: float, xi: float, d: float, r: float, dt: float, n_sub: int, h: float,
                check: bool, c: float, h0: float, hs: float, hmin: float, area: float,
                amb: float, r_hot: float, supply: float, r_sh: float, r_ds: float,
                r_ser: float, pulse_f: float, r_lead: float, bound: bool, lat: float,
                h_lo: float, h_hi: float, c_lo: float, c_hi: float, top: float,
                ) -> tuple[float, float, bool]:
    """One wire's estimate over one frame: ``(T °C, austenite fraction, ahead)``.

    ``d`` is the duty that heated the wire (0..255), ``r`` its measured resistance
    (nan: unknown), ``dt`` the interval in ``n_sub`` substeps of ``h``; ``check``:
    run the look-ahead (``ahead``: the estimate is at ``top`` or reaches it within
    one more interval at ``d``; False when not checked). The rest are the wire's
    constants, in the order of :meth:`smarig.control.heat_budget.HeatSupervisor._wire_consts`;
    ``lat`` 0: no latent heat (the fraction is returned as given).
    """
    if math.isfinite(r):
        r = r_hot if r_hot > r else r
    else:
        r = r_hot
    f = 0.0 if 0.0 > d else d
    f = (_DUTY_TOP if _DUTY_TOP < f else f) / _DUTY_TOP
    f = f + (1.0 - f) * pulse_f
    i = supply / (r + r_sh + r_ds + r_ser)
    lead = r - r_lead
    p = f * i * i * (0.0 if 0.0 > lead else lead)
    latent = lat > 0.0
    if latent:
        t_c, xi = _advance_latent(t_c, xi, p, dt, c, h0, hs, hmin, area, amb, lat, h_lo, h_hi,
                                  c_lo, c_hi)
    else:
        for _ in range(n_sub):
            hh = h0 + hs * (t_c - amb)
            if hmin > hh:
                hh = hmin
            t_c += h * (p - hh * area * (t_c - amb)) / c
    if not check:
        return t_c, xi, False
    ahead = t_c >= top
    if ahead or not d > 0:
        return t_c, xi, ahead
    # see HeatSupervisor.update: where the bound shows the look-ahead cannot reach the limit
    if (bound and p >= 0.0 and (t_c if t_c > amb else amb) + dt * p / c * (1.0 + 1e-9)
            + 1e-9 * (abs(top) + 1.0) < top):
        return t_c, xi, False
    if latent:
        return t_c, xi, _advance_latent(t_c, xi, p, dt, c, h0, hs, hmin, area, amb, lat, h_lo,
                                        h_hi, c_lo, c_hi)[0] >= top
    t_a = t_c
    for _ in range(n_sub):
        hh = h0 + hs * (t_a - amb)
        if hmin > hh:
            hh = hmin
        t_a += h * (p - hh * area * (t_a - amb)) / c
    return t_c, xi, t_a >= top


#: Columns of :func:`supervise`'s constants array, one row per wire: 0 (disabled) or 1,
#: then the constants of :func:`wire_update` after its state, in its order (``bound`` as
#: 0.0 / 1.0).
K_ON = 0
NK = 21


@_jit
def supervise(st: Any, kk: Any, x: Any, dt: float, n_sub: int, h: float) -> int:
    """Every wire's :func:`wire_update` for one frame, in wire order; the first wire whose
    look-ahead reaches its limit (the wires after it are not checked), or -1.

    ``st``: per wire (rows) the estimate, the austenite fraction and the peak, updated in
    place; ``kk``: per wire the constants (columns ``K_ON``, then :func:`wire_update`'s);
    ``x``: the duty and the resistance of wire ``k`` at ``2 k`` and ``2 k + 1``.
    """
    trip = -1
    for k in range(st.shape[0]):
        c = kk[k]
        if c[K_ON] == 0.0:
            continue
        t_c, xi, ahead = wire_update(st[k, 0], st[k, 1], x[2 * k], x[2 * k + 1], dt, n_sub, h,
                                     trip < 0, c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8],
                                     c[9], c[10], c[11], c[12], c[13], c[14] != 0.0, c[15],
                                     c[16], c[17], c[18], c[19], c[20])  # fmt: skip
        st[k, 0] = t_c
        st[k, 1] = xi
        if t_c > st[k, 2]:  # max(peak, t_c)
            st[k, 2] = t_c
        if ahead:
            trip = k
    return trip


@_jit
def supervise3(st: Any, kk: Any, dt: float, d0: float, r0: float, d1: float, r1: float,
               d2: float, r2: float) -> int:
    """:func:`supervise` for up to three wires, their duties and resistances as arguments
    (those of absent wires ignored) and the substeps of ``dt`` worked out as
    :meth:`smarig.control.heat_budget.HeatSupervisor.update` does; the same numbers."""
    n_sub = max(1, math.ceil(dt / _SUBSTEP_S))
    h = dt / n_sub
    x = np.empty(6)
    x[0], x[1], x[2], x[3], x[4], x[5] = d0, r0, d1, r1, d2, r2
    return supervise(st, kk, x, dt, n_sub, h)


def entry_point(fn: Any) -> Any:
    """The compiled function of numba dispatcher ``fn`` once it has exactly one signature
    (called directly it skips the dispatcher's type resolution), else ``fn``."""
    try:
        sigs = fn.signatures
        return fn.overloads[sigs[0]].entry_point if len(sigs) == 1 else fn
    except (AttributeError, KeyError, IndexError):
        return fn
