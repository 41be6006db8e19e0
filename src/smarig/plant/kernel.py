"""The plant's per-step physics, one implementation for the rig, the batch and the fit's replay.

Every function here works on plain float64/int64 arrays so that numba can
compile it (``@njit(cache=True)``); the time loops of the batch and of the
replay run inside the compiled code. Without numba (not installed, or
``SMARIG_NO_NUMBA=1`` in the environment) the same source runs as plain
Python, with a warning: the results are the same (tests hold the two to 1e-9
relative), only slower. :func:`reference` loads this file a second time as a
pure-Python module, which is how the tests compare the two.

Nothing here imports numba at import time of :mod:`smarig.plant`'s callers:
:mod:`smarig.plant.rig` imports this module when a rig is built.

Layout (see docs/simulator.md for the physics)
----------------------------------------------

A wire is ``nn`` nodes along its length (``nn = 1`` is the lumped model of
eq. 6-1) plus, when its end heat capacity is positive, two end nodes (the
clamp/crimp at each end), each conducting to the wire's first/last node and
to the frame (at ambient). Per wire:

- ``P[w, :]``: parameters (indices ``P_*`` below), built by :func:`pack`;
- ``S[w, k, :]``: state of wire node k: temperature, austenite fraction and
  the loop memory of the kinetics (indices ``S_*``);
- ``E[w, 0:2]``: end-node temperatures;
- ``OUT[w, :]``: per-wire outputs after each step (indices ``O_*``): tap
  resistance, mean temperature, mean fraction, free contraction.
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
import warnings
from typing import Any

import numpy as np

_PURE = __name__.endswith("_kernel_ref") or os.environ.get("SMARIG_NO_NUMBA", "") not in ("", "0")

if _PURE:
    COMPILED = False

    def _jit(f: Any) -> Any:
        return f

else:
    try:
        import numba

        COMPILED = True

        def _jit(f: Any) -> Any:
            return numba.njit(cache=True, error_model="numpy")(f)

    except ImportError:  # pragma: no cover - exercised by the SMARIG_NO_NUMBA test instead
        COMPILED = False
        warnings.warn(
            "smarig.plant: numba is not installed; the plant runs as plain Python "
            "(same results, about 50-100x slower). pip install numba to compile it.",
            RuntimeWarning,
            stacklevel=2,
        )

        def _jit(f: Any) -> Any:
            return f


if _PURE and not __name__.endswith("_kernel_ref"):
    warnings.warn(
        "smarig.plant: SMARIG_NO_NUMBA is set; the plant runs as plain Python (same results, slower)",
        RuntimeWarning,
        stacklevel=2,
    )

# ---------------------------------------------------------------- parameter indices
P_AMB = 0
P_CAP = 1  # heat capacity of one wire node, J/K
P_LM = 2  # latent heat of a full transformation of one node, J
P_AREA = 3  # convective surface of one node, m^2
P_H0 = 4
P_HS = 5
P_HMIN = 6
P_GN = 7  # node-node axial conductance, W/K
P_GE = 8  # end node - first/last wire node conductance, W/K (0: no end nodes)
P_CE = 9  # heat capacity of one end node, J/K
P_GF = 10  # end node - frame conductance, W/K
P_RLEAD = 11  # lead + contact resistance inside the taps at r_ref, ohm
P_ALEAD = 12  # temperature coefficient of r_lead as a whole, 1/K (end part x its TCR)
P_LEADHEAT = 13  # fraction of the lead heat delivered to the end nodes (half each)
P_RM = 14
P_SM = 15
P_RA = 16
P_SA = 17
P_RREF = 18
P_AS = 19
P_AF = 20
P_MS = 21
P_MF = 22
P_Q = 23
P_E = 24
P_TS = 25  # t_minor_s (nan: no polynomial range)
P_TF = 26
P_MSS = 27
P_MSF = 28
P_POLY = 29  # 5 coefficients m4..m0
P_NINC = 34
P_INC_NT = 35  # 8 each
P_INC_J = 43
P_INC_DROP = 51
P_STROKE = 59
P_LEN = 60
P_ALM = 61
P_ALA = 62
P_V = 63  # supply, V
P_RS = 64  # shunt + r_ds_on + series, ohm
P_SUB = 65  # longest internal step, s
P_NN = 66  # number of wire nodes (as float)
P_XIMIN = 67  # fraction threshold used by nothing yet (kept 0)
NP = 68
MAX_INC = 8

# ---------------------------------------------------------------- state indices
S_T = 0
S_XI = 1
S_ENG = 2
S_STAGE = 3
S_TI = 4
S_XIR = 5
S_J = 6
S_TII = 7
S_MSEFF = 8
S_XITOP = 9
NS = 10

O_R = 0
O_T = 1
O_XI = 2
O_U = 3
O_TMAX = 4
NO = 5

INCREASE = 0.0
MAINTAIN = 1.0
DECREASE = 2.0

MAX_REFINE = 2


@_jit
def _cosf(x: float) -> float:
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * x))


@_jit
def _xi_heating(p: np.ndarray, t: float) -> float:
    return _cosf((t - p[P_AS]) / (p[P_AF] - p[P_AS]))


@_jit
def _interp_inc(p: np.ndarray, x: float, col: int) -> float:
    n = int(p[P_NINC])
    if x <= p[P_INC_NT]:
        return p[col]
    for i in range(1, n):
        if x <= p[P_INC_NT + i]:
            w = (x - p[P_INC_NT + i - 1]) / (p[P_INC_NT + i] - p[P_INC_NT + i - 1])
            return p[col + i - 1] + w * (p[col + i] - p[col + i - 1])
    return p[col + n - 1]


@_jit
def _new_loop(p: np.ndarray, s: np.ndarray, t_peak: float, xi_peak: float) -> None:
    ts = p[P_TS]
    tf = p[P_TF]
    in_poly = (not math.isnan(ts)) and ts <= t_peak <= tf
    if in_poly:
        nt = (t_peak - ts) / (tf - ts)
        nt_ms = (
            ((p[P_POLY] * nt + p[P_POLY + 1]) * nt + p[P_POLY + 2]) * nt + p[P_POLY + 3]
        ) * nt + p[P_POLY + 4]
        ms = p[P_MSF] + nt_ms * (p[P_MSS] - p[P_MSF])
        j = _interp_inc(p, nt, P_INC_J)
        drop = _interp_inc(p, nt, P_INC_DROP)
    else:
        ms = p[P_Q] * _xi_heating(p, t_peak) + p[P_E]
        j = 0.0
        drop = 0.0
    if j > 1.0 - xi_peak:
        j = 1.0 - xi_peak
    s[S_TI] = t_peak
    s[S_XIR] = xi_peak
    s[S_J] = j
    t_ii = t_peak - drop if (j > 0.0 and drop > 0.0) else t_peak
    s[S_TII] = t_ii
    s[S_XITOP] = xi_peak + j
    m = ms if ms < t_ii else t_ii
    s[S_MSEFF] = m if m > p[P_MS] else p[P_MS]
    s[S_STAGE] = INCREASE if t_ii < t_peak else MAINTAIN


@_jit
def _branch(p: np.ndarray, s: np.ndarray, t_new: float, heating: bool) -> float:
    xi = s[S_XI]
    x = (t_new - p[P_AS]) / (p[P_AF] - p[P_AS])
    xh = 0.0 if x <= 0.0 else (1.0 if x >= 1.0 else 0.5 * (1.0 - math.cos(math.pi * x)))
    if heating:
        return xh if xh > xi else xi
    y = (t_new - p[P_MF]) / (s[S_MSEFF] - p[P_MF])
    top = s[S_XITOP]
    if y <= 0.0:
        tgt = 0.0
    elif y >= 1.0:
        tgt = top
    else:
        tgt = top * 0.5 * (1.0 - math.cos(math.pi * y))
    v = tgt if tgt < xi else xi
    return xh if xh > v else v


@_jit
def _update(p: np.ndarray, s: np.ndarray, t_new: float) -> float:
    t_old = s[S_T]
    xi = s[S_XI]
    x = (t_new - p[P_AS]) / (p[P_AF] - p[P_AS])
    xh = 0.0 if x <= 0.0 else (1.0 if x >= 1.0 else 0.5 * (1.0 - math.cos(math.pi * x)))
    if t_new > t_old:
        if xh > xi:
            xi = xh
            s[S_ENG] = 1.0
    elif t_new < t_old:
        if s[S_ENG] != 0.0:
            _new_loop(p, s, t_old, xi)
            s[S_ENG] = 0.0
        stage = s[S_STAGE]
        if stage == INCREASE:
            if t_new > s[S_TII]:
                target = s[S_XIR] + s[S_J] * (s[S_TI] - t_new) / (s[S_TI] - s[S_TII])
                if target > xi:
                    xi = target
            else:
                stage = MAINTAIN
                if s[S_XITOP] > xi:
                    xi = s[S_XITOP]
        if stage == MAINTAIN and t_new < s[S_MSEFF]:
            stage = DECREASE
        if stage == DECREASE:
            y = (t_new - p[P_MF]) / (s[S_MSEFF] - p[P_MF])
            top = s[S_XITOP]
            if y <= 0.0:
                target = 0.0
            elif y >= 1.0:
                target = top
            else:
                target = top * 0.5 * (1.0 - math.cos(math.pi * y))
            if target < xi:
                xi = target
        s[S_STAGE] = stage
        if xi < xh:
            xi = xh
    s[S_T] = t_new
    s[S_XI] = xi
    return xi


@_jit
def _enthalpy_root(
    p: np.ndarray,
    s: np.ndarray,
    t: float,
    t1: float,
    e: float,
    cap: float,
    lm: float,
    heating: bool,
) -> float:
    """T1 with cap (T1 - t) + lm (xi(T1) - xi) = e on the current branch (secant, then Illinois)."""
    xi0 = s[S_XI]
    dx = _branch(p, s, t1, heating) - xi0
    span = t1 - t
    sl = dx / span if (dx > 0.0 and span != 0.0) else 0.0
    c = t + e / (cap + lm * sl)
    gc = cap * (c - t) + lm * (_branch(p, s, c, heating) - xi0) - e
    tol = 1e-4 * (abs(e) + 1e-12)
    g1 = cap * span + lm * dx - e
    if not (abs(gc) > tol and abs(g1) > tol and e != 0.0 and (g1 > 0.0) == (e > 0.0)):
        return c
    a = t
    ga = -e
    b = t1
    gb = g1
    side = 0
    for k in range(MAX_REFINE):
        if (gc > 0.0) == (gb > 0.0):
            b = c
            gb = gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a = c
            ga = gc
            if side == 1:
                gb *= 0.5
            side = 1
        c = (a * gb - b * ga) / (gb - ga)
        if k == MAX_REFINE - 1:
            break
        gc = cap * (c - t) + lm * (_branch(p, s, c, heating) - xi0) - e
        if abs(gc) <= tol or abs(b - a) < 1e-9:
            break
    return c


@_jit
def _node_r(p: np.ndarray, t: float, xi: float) -> float:
    """Resistance line of the whole wire (leads included) at node state (t, xi), ohm."""
    d = t - p[P_RREF]
    return xi * (p[P_RA] + p[P_SA] * d) + (1.0 - xi) * (p[P_RM] + p[P_SM] * d)


@_jit
def _lead_r(p: np.ndarray, e: np.ndarray) -> float:
    if p[P_GE] > 0.0:
        te = 0.5 * (e[0] + e[1])
    else:
        te = p[P_RREF]
    return p[P_RLEAD] * (1.0 + p[P_ALEAD] * (te - p[P_RREF]))


@_jit
def _outputs(p: np.ndarray, s: np.ndarray, e: np.ndarray, nn: int, out: np.ndarray) -> None:
    """Tap resistance, mean T, mean xi, free contraction (m), hottest node (into ``out``)."""
    rl0 = p[P_RLEAD]
    rsum = 0.0
    tsum = 0.0
    xsum = 0.0
    exp = 0.0
    tmax = -1e300
    amb = p[P_AMB]
    alm = p[P_ALM]
    ala = p[P_ALA]
    for k in range(nn):
        t = s[k, S_T]
        xi = s[k, S_XI]
        rsum += _node_r(p, t, xi) - rl0
        tsum += t
        xsum += xi
        exp += (alm * (1.0 - xi) + ala * xi) * (t - amb)
        if t > tmax:
            tmax = t
    inv = 1.0 / nn
    if nn == 1 and p[P_ALEAD] == 0.0:
        out[O_R] = _node_r(p, s[0, S_T], s[0, S_XI])  # the lumped form, to the last bit
    else:
        out[O_R] = rsum * inv + _lead_r(p, e)
    out[O_T] = tsum * inv
    out[O_XI] = xsum * inv
    out[O_U] = p[P_STROKE] * xsum * inv - p[P_LEN] * exp * inv
    out[O_TMAX] = tmax


@_jit
def advance_wire(
    p: np.ndarray, s: np.ndarray, e: np.ndarray, out: np.ndarray, dt: float, duty: float
) -> None:
    """Integrate one wire ``dt`` seconds at MOSFET on-fraction ``duty``.

    Explicit Euler in steps of at most ``P_SUB``: the heat of each node over a
    step (Joule heat of its share of the wire resistance, convection, axial
    conduction from the start-of-step temperatures) is split between sensible
    and latent heat by the enthalpy root; the end nodes take the lead/contact
    heat and conduct to the frame.
    """
    nn = int(p[P_NN])
    sub = p[P_SUB]
    n = 1 if dt <= sub else int(math.ceil(dt / sub))
    h = dt / n
    cap = p[P_CAP]
    lm = p[P_LM]
    amb = p[P_AMB]
    h0 = p[P_H0]
    hs = p[P_HS]
    hmin = p[P_HMIN]
    area = p[P_AREA]
    gn = p[P_GN]
    ge = p[P_GE]
    rl0 = p[P_RLEAD]
    ends = ge > 0.0
    inv = 1.0 / nn
    for _ in range(n):
        r_tap = out[O_R]
        i = p[P_V] / (r_tap + p[P_RS])
        i2d = duty * i * i
        e0 = 0.0
        e1 = 0.0
        p_lead = 0.0
        q0 = 0.0
        q1 = 0.0
        if ends:
            e0 = e[0]
            e1 = e[1]
            p_lead = i2d * _lead_r(p, e) * p[P_LEADHEAT] * 0.5
            q0 = ge * (s[0, S_T] - e0)
            q1 = ge * (s[nn - 1, S_T] - e1)
        t_left = 0.0  # start-of-step temperature of node k - 1
        for k in range(nn):
            sk = s[k]
            t = sk[S_T]
            pk = i2d * (_node_r(p, t, sk[S_XI]) - rl0) * inv
            dtk = t - amb
            hc = h0 + hs * dtk
            if hc < hmin:
                hc = hmin
            if nn > 1 or ends:
                cond = 0.0
                if k > 0:
                    cond += gn * (t_left - t)
                if k < nn - 1:
                    cond += gn * (s[k + 1, S_T] - t)
                if ends:
                    if k == 0:
                        cond -= q0
                    if k == nn - 1:
                        cond -= q1
                ek = h * (pk - hc * area * dtk + cond)
            else:
                ek = h * (pk - hc * area * dtk)
            t_left = t
            t1 = t + ek / cap
            if lm > 0.0 and t1 != t:
                heating = t1 > t
                if not heating and sk[S_ENG] != 0.0:
                    _new_loop(p, sk, t, sk[S_XI])
                    sk[S_ENG] = 0.0
                t1 = _enthalpy_root(p, sk, t, t1, ek, cap, lm, heating)
            _update(p, sk, t1)
        if ends:
            ce = p[P_CE]
            gf = p[P_GF]
            e[0] = e0 + h * (p_lead + q0 - gf * (e0 - amb)) / ce
            e[1] = e1 + h * (p_lead + q1 - gf * (e1 - amb)) / ce
        _outputs(p, s, e, nn, out)


@_jit
def step_wires(
    P: np.ndarray, S: np.ndarray, E: np.ndarray, OUT: np.ndarray, dt: float, duties: np.ndarray
) -> None:
    """Advance every wire ``dt`` seconds, wire w at on-fraction ``duties[w]`` (clipped to [0, 1])."""
    for w in range(P.shape[0]):
        d = duties[w]
        d = 0.0 if d < 0.0 else (1.0 if d > 1.0 else d)
        advance_wire(P[w], S[w], E[w], OUT[w], dt, d)


@_jit
def run_wires(
    P: np.ndarray,
    S: np.ndarray,
    E: np.ndarray,
    OUT: np.ndarray,
    dt: float,
    duties: np.ndarray,
    every: int,
    rec: np.ndarray,
) -> None:
    """Time loop: step ``duties.shape[0]`` times, row i of ``duties`` (n_wires,) for step i.

    After every ``every``-th step (every > 0) the outputs ``OUT`` are copied into
    ``rec[i // every]`` (shape (n_rec, n_wires, NO)).
    """
    for i in range(duties.shape[0]):
        step_wires(P, S, E, OUT, dt, duties[i])
        if every > 0 and (i + 1) % every == 0:
            j = (i + 1) // every - 1
            if j < rec.shape[0]:
                rec[j] = OUT


@_jit
def replay_wire(
    p: np.ndarray,
    s: np.ndarray,
    e: np.ndarray,
    out: np.ndarray,
    settle_steps: int,
    settle_dt: float,
    settle_duty: float,
    dts: np.ndarray,
    duties: np.ndarray,
    c0: float,
    cd: float,
    k_spring: float,
    f0: float,
    disp_m: np.ndarray,
    r_ohm: np.ndarray,
    temp: np.ndarray,
    xis: np.ndarray,
) -> None:
    """The fit's replay of one run (smarig.fit.replay): settle, then sample i before step i."""
    for _ in range(settle_steps):
        advance_wire(p, s, e, out, settle_dt, settle_duty)
    n = disp_m.shape[0]
    for i in range(n):
        xi = out[O_XI]
        disp_m[i] = (out[O_U] - f0 * cd * xi) / (1.0 + k_spring * (c0 + cd * xi))
        r_ohm[i] = out[O_R]
        temp[i] = out[O_T]
        xis[i] = xi
        if i < n - 1:
            d = duties[i]
            d = 0.0 if d < 0.0 else (1.0 if d > 1.0 else d)
            advance_wire(p, s, e, out, dts[i], d)


# ---------------------------------------------------------------- building the arrays (Python)


def pack(wire: Any, rig: Any) -> np.ndarray:
    """Parameter vector of one wire in its circuit (WireParams, RigParams)."""
    p = np.zeros(NP)
    nn = int(wire.n_nodes)
    ends = wire.end_heat_capacity_j_k > 0.0
    p[P_AMB] = wire.ambient_c
    p[P_CAP] = wire.heat_capacity_j_k / nn
    p[P_LM] = wire.latent_heat_j_kg * wire.mass_kg / nn
    p[P_AREA] = wire.surface_m2 / nn
    p[P_H0] = wire.h0_w_m2k
    p[P_HS] = wire.h_slope_w_m2k2
    p[P_HMIN] = 0.5 * wire.h0_w_m2k
    dx = wire.length_m / nn
    p[P_GN] = wire.conductivity_w_mk * wire.area_m2 / dx
    # end node to the middle of the first wire node (half a node of wire), in series
    # with the crimp's own contact conductance
    if ends:
        g_half = wire.conductivity_w_mk * wire.area_m2 / (0.5 * dx)
        p[P_GE] = 1.0 / (1.0 / g_half + 1.0 / wire.end_contact_w_k)
    p[P_CE] = wire.end_heat_capacity_j_k
    p[P_GF] = wire.end_frame_w_k
    p[P_RLEAD] = wire.r_lead_ohm
    p[P_ALEAD] = wire.lead_tcr_per_k * wire.lead_heat_fraction if ends else 0.0
    p[P_LEADHEAT] = wire.lead_heat_fraction if ends else 0.0
    p[P_RM] = wire.r_m_ohm
    p[P_SM] = wire.r_m_slope_ohm_k
    p[P_RA] = wire.r_a_ohm
    p[P_SA] = wire.r_a_slope_ohm_k
    p[P_RREF] = wire.r_ref_c
    p[P_AS] = wire.as_c
    p[P_AF] = wire.af_c
    p[P_MS] = wire.ms_c
    p[P_MF] = wire.mf_c
    p[P_Q] = wire.q_c
    p[P_E] = wire.e_c
    p[P_TS] = math.nan if wire.t_minor_s_c is None else wire.t_minor_s_c
    p[P_TF] = math.nan if wire.t_minor_f_c is None else wire.t_minor_f_c
    p[P_MSS] = wire.ms_s_c
    p[P_MSF] = wire.ms_f_c
    p[P_POLY : P_POLY + 5] = wire.ms_poly
    ninc = len(wire.increase_nt)
    if ninc > MAX_INC:
        raise ValueError(f"{wire.name}: at most {MAX_INC} increase-stage points, got {ninc}")
    p[P_NINC] = ninc
    p[P_INC_NT : P_INC_NT + ninc] = wire.increase_nt
    p[P_INC_J : P_INC_J + ninc] = wire.increase_j
    p[P_INC_DROP : P_INC_DROP + ninc] = wire.increase_drop_k
    p[P_STROKE] = wire.stroke_m
    p[P_LEN] = wire.length_m
    p[P_ALM] = wire.alpha_m_per_k
    p[P_ALA] = wire.alpha_a_per_k
    p[P_V] = rig.supply_v
    p[P_RS] = rig.r_shunt_ohm + rig.r_ds_on_ohm + rig.r_series_ohm
    p[P_SUB] = rig.max_substep_s
    p[P_NN] = nn
    return p


def init_state(wire: Any, p: np.ndarray, s: np.ndarray, e: np.ndarray, out: np.ndarray) -> None:
    """Rest state at the wire's ambient (xi0 clipped to the envelope), as the kinetics' PhaseState."""
    nn = int(p[P_NN])
    t0 = wire.ambient_c
    lo = _cosf((t0 - wire.as_c) / (wire.af_c - wire.as_c))
    hi = _cosf((t0 - wire.mf_c) / (wire.ms_c - wire.mf_c))
    xi = min(max(wire.xi0, lo), hi)
    for k in range(nn):
        s[k, S_T] = t0
        s[k, S_XI] = xi
        s[k, S_ENG] = 0.0
        s[k, S_STAGE] = DECREASE
        s[k, S_TI] = t0
        s[k, S_XIR] = xi
        s[k, S_J] = 0.0
        s[k, S_TII] = t0
        s[k, S_MSEFF] = wire.ms_c
        s[k, S_XITOP] = xi if xi > 0.0 else 1.0
    e[0] = e[1] = t0
    _outputs(p, s, e, nn, out)


def build(wires: Any, rig: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(P, S, E, OUT) arrays for ``wires`` (WireParams sequence) in circuit ``rig``."""
    n = len(wires)
    nmax = max(int(w.n_nodes) for w in wires)
    P = np.empty((n, NP))
    S = np.zeros((n, nmax, NS))
    E = np.zeros((n, 2))
    OUT = np.zeros((n, NO))
    for k, w in enumerate(wires):
        P[k] = pack(w, rig)
        init_state(w, P[k], S[k], E[k], OUT[k])
    return P, S, E, OUT


def reference() -> Any:
    """This module loaded again as plain Python (no numba), for the agreement tests."""
    name = "smarig.plant._kernel_ref"
    mod = sys.modules.get(name)
    if mod is None:
        spec = importlib.util.spec_from_file_location(name, __file__)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return mod
