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
  the loop memory of the kinetics (indices ``S_*``), and its constants: its
  transformation-temperature offset and, from its length (equal nodes, or
  graded by ``node_grading``: :func:`node_lengths`), its heat capacity, latent
  heat, surface, share of the wire and conductance to the next node;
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

prange: Any = range  # numba.prange when compiled (parallel loops), else the builtin

if _PURE:
    COMPILED = False

    def _jit(f: Any) -> Any:
        return f

    _pjit = _gjit = _jit

else:
    try:
        import numba

        COMPILED = True

        def _jit(f: Any) -> Any:
            return numba.njit(cache=True, error_model="numpy")(f)

        def _pjit(f: Any) -> Any:
            return numba.njit(cache=True, error_model="numpy", parallel=True)(f)

        def _gjit(f: Any) -> Any:
            # releases the GIL while it runs: the fit replays on several threads at once
            return numba.njit(cache=True, error_model="numpy", nogil=True)(f)

        prange = numba.prange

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

        _pjit = _gjit = _jit


if _PURE and not __name__.endswith("_kernel_ref"):
    warnings.warn(
        "smarig.plant: SMARIG_NO_NUMBA is set; the plant runs as plain Python (same results, slower)",
        RuntimeWarning,
        stacklevel=2,
    )

# ---------------------------------------------------------------- parameter indices
P_AMB = 0
# P_CAP, P_LM, P_AREA, P_GN: of one of nn equal nodes (a graded wire's own are in S)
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
P_SPREAD = 67  # half-width of the nodes' transformation-temperature spread, K
P_GRADED = 68  # 1.0: the nodes have their own lengths (S_CAPK .. S_GR; see node_lengths), else 0.0
NP = 69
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
S_SHIFT = 10  # this node's transformation-temperature offset, K (constant; see node_shifts)
# constants of node k from its length (kernel.node_lengths; the uniform mesh: P_CAP .. P_GN)
S_CAPK = 11  # heat capacity, J/K
S_LMK = 12  # latent heat of a full transformation, J
S_AREAK = 13  # convective surface, m^2
S_WK = 14  # length / wire length: its share of the Joule heat, resistance, stroke and strain
S_GR = 15  # conductance to node k + 1, W/K (0 for the last node)
NS = 16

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
def _xi_heating(P: np.ndarray, w: int, t: float) -> float:
    return _cosf((t - P[w, P_AS]) / (P[w, P_AF] - P[w, P_AS]))


@_jit
def _interp_inc(P: np.ndarray, w: int, x: float, col: int) -> float:
    n = int(P[w, P_NINC])
    if x <= P[w, P_INC_NT]:
        return P[w, col]
    for i in range(1, n):
        if x <= P[w, P_INC_NT + i]:
            f = (x - P[w, P_INC_NT + i - 1]) / (P[w, P_INC_NT + i] - P[w, P_INC_NT + i - 1])
            return P[w, col + i - 1] + f * (P[w, col + i] - P[w, col + i - 1])
    return P[w, col + n - 1]


@_jit
def _new_loop(P: np.ndarray, S: np.ndarray, w: int, k: int, t_peak: float, xi_peak: float) -> None:
    d = S[w, k, S_SHIFT]  # the node's transformation temperatures are the wire's + d
    ts = P[w, P_TS] + d
    tf = P[w, P_TF] + d
    in_poly = (not math.isnan(ts)) and ts <= t_peak <= tf
    if in_poly:
        nt = (t_peak - ts) / (tf - ts)
        nt_ms = (
            ((P[w, P_POLY] * nt + P[w, P_POLY + 1]) * nt + P[w, P_POLY + 2]) * nt + P[w, P_POLY + 3]
        ) * nt + P[w, P_POLY + 4]
        ms = P[w, P_MSF] + nt_ms * (P[w, P_MSS] - P[w, P_MSF]) + d
        j = _interp_inc(P, w, nt, P_INC_J)
        drop = _interp_inc(P, w, nt, P_INC_DROP)
    else:
        ms = P[w, P_Q] * _xi_heating(P, w, t_peak - d) + P[w, P_E] + d
        j = 0.0
        drop = 0.0
    if j > 1.0 - xi_peak:
        j = 1.0 - xi_peak
    S[w, k, S_TI] = t_peak
    S[w, k, S_XIR] = xi_peak
    S[w, k, S_J] = j
    t_ii = t_peak - drop if (j > 0.0 and drop > 0.0) else t_peak
    S[w, k, S_TII] = t_ii
    S[w, k, S_XITOP] = xi_peak + j
    m = ms if ms < t_ii else t_ii
    S[w, k, S_MSEFF] = m if m > P[w, P_MS] + d else P[w, P_MS] + d
    S[w, k, S_STAGE] = INCREASE if t_ii < t_peak else MAINTAIN


# The per-node kinetics, the enthalpy root and the resistance line take and return plain
# floats: a compiled function that takes an array counts a reference to it on entry and
# exit (two atomic operations each), which in the hot loop cost more than the physics and
# stop the processor from overlapping independent wires. Only the time loops and the rare
# start of a cooling loop (_new_loop) touch the arrays.


@_jit
def _xh(a_s: float, a_f: float, t: float) -> float:
    """Heating envelope (the major loop's austenite fraction on heating) at ``t``; at most 1.0."""
    d = t - a_s
    if d <= 0.0 and a_f > a_s:  # x <= 0 without the division
        return 0.0
    x = d / (a_f - a_s)
    return 0.0 if x <= 0.0 else (1.0 if x >= 1.0 else 0.5 * (1.0 - math.cos(math.pi * x)))


@_jit
def _cool_target(mf: float, mseff: float, top: float, t: float) -> float:
    """Cooling target of the current loop (from ``top`` at Ms_eff to 0 at Mf) at ``t``."""
    d = t - mf
    if d <= 0.0 and mseff > mf:  # y <= 0 without the division
        return 0.0
    y = d / (mseff - mf)
    if y <= 0.0:
        return 0.0
    if y >= 1.0:
        return top
    return top * 0.5 * (1.0 - math.cos(math.pi * y))


@_jit
def _branch(
    a_s: float,
    a_f: float,
    mf: float,
    mseff: float,
    top: float,
    xi: float,
    t_new: float,
    heating: bool,
) -> tuple[float, float, float]:
    """Fraction at ``t_new`` on the current branch from fraction ``xi`` (no state change).

    Returns (fraction, heating envelope at ``t_new``, cooling target at
    ``t_new``), the last two for :func:`_update`, which would compute the same
    numbers again. The target is 0 and not computed when ``heating``; the
    envelope is -1 and not computed where the fraction it is compared with is
    already 1 (the envelope never exceeds 1.0, so the comparison cannot change
    the result; this skips a cosine for every step of a fully austenitic wire
    between Af and As).
    """
    if heating:
        if xi >= 1.0:
            return xi, -1.0, 0.0
        xh = _xh(a_s, a_f, t_new)
        return (xh if xh > xi else xi), xh, 0.0
    tgt = _cool_target(mf, mseff, top, t_new)
    v = tgt if tgt < xi else xi
    if v >= 1.0:
        return v, -1.0, tgt
    xh = _xh(a_s, a_f, t_new)
    return (xh if xh > v else v), xh, tgt


@_jit
def _update(
    a_s: float,
    a_f: float,
    mf: float,
    t_old: float,
    xi: float,
    eng: float,
    stage: float,
    ti: float,
    xir: float,
    j: float,
    tii: float,
    mseff: float,
    top: float,
    t_new: float,
    known: bool,
    xh_new: float,
    tgt_new: float,
) -> tuple[float, float, float]:
    """Kinetics of one node from ``t_old`` to ``t_new``: the new (xi, engaged flag, stage).

    A cooling step (``t_new < t_old``) of a node still engaged on heating
    must first start its cooling loop (:func:`_new_loop`, which sets the loop
    memory ``stage .. top`` and clears ``eng``); the callers do that before
    reading the state they pass here. With ``known``, ``tgt_new`` is the
    cooling target at ``t_new`` from :func:`_branch` with this state, and
    ``xh_new`` the heating envelope there when it is not negative, so they are
    not computed again. The envelope (at most 1.0) is compared only with a
    fraction under 1.0.
    """
    if t_new > t_old:
        if xi < 1.0:
            xh = xh_new if (known and xh_new >= 0.0) else _xh(a_s, a_f, t_new)
            if xh > xi:
                xi = xh
                eng = 1.0
    elif t_new < t_old:
        if stage == INCREASE:
            if t_new > tii:
                target = xir + j * (ti - t_new) / (ti - tii)
                if target > xi:
                    xi = target
            else:
                stage = MAINTAIN
                if top > xi:
                    xi = top
        if stage == MAINTAIN and t_new < mseff:
            stage = DECREASE
        if stage == DECREASE:
            target = tgt_new if known else _cool_target(mf, mseff, top, t_new)
            if target < xi:
                xi = target
        if xi < 1.0:
            xh = xh_new if (known and xh_new >= 0.0) else _xh(a_s, a_f, t_new)
            if xi < xh:
                xi = xh
    return xi, eng, stage


@_jit
def _enthalpy_root(
    a_s: float,
    a_f: float,
    mf: float,
    mseff: float,
    top: float,
    xi0: float,
    t: float,
    t1: float,
    e: float,
    cap: float,
    lm: float,
    heating: bool,
) -> tuple[float, bool, float, float]:
    """T1 with cap (T1 - t) + lm (xi(T1) - xi0) = e on the current branch (secant, then Illinois).

    Returns (T1, known, xh, tgt): with ``known`` the root is the last point
    :func:`_branch` was evaluated at and ``xh``, ``tgt`` are its envelope and
    target there (for :func:`_update`).
    """
    b1, xh, tg = _branch(a_s, a_f, mf, mseff, top, xi0, t1, heating)
    dx = b1 - xi0
    if dx == 0.0:
        # no transformation on this branch up to t1: the root is t1 itself (the secant
        # below would give t + e / cap, the caller's t1 to the last bit, and evaluate
        # the branch there again)
        return t1, True, xh, tg
    span = t1 - t
    g1 = cap * span + lm * dx - e
    if dx > 0.0 and span != 0.0:
        sl = dx / span
        c = t + e / (cap + lm * sl)
        bc, xh, tg = _branch(a_s, a_f, mf, mseff, top, xi0, c, heating)
        gc = cap * (c - t) + lm * (bc - xi0) - e
    else:
        # no slope (a fraction that falls, mostly: the cooling branch): the first trial
        # point t + e / (cap + lm * 0) is the caller's t1 to the last bit, so the branch
        # there is the one above (xh, tg) and its residual is g1; not evaluated again
        c = t1
        gc = g1
    tol = 1e-4 * (abs(e) + 1e-12)
    if not (abs(gc) > tol and abs(g1) > tol and e != 0.0 and (g1 > 0.0) == (e > 0.0)):
        return c, True, xh, tg
    a = t
    ga = -e
    b = t1
    gb = g1
    side = 0
    for it in range(MAX_REFINE):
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
        if it == MAX_REFINE - 1:
            break
        bc, xh, tg = _branch(a_s, a_f, mf, mseff, top, xi0, c, heating)
        gc = cap * (c - t) + lm * (bc - xi0) - e
        if abs(gc) <= tol or abs(b - a) < 1e-9:
            return c, True, xh, tg
    return c, False, 0.0, 0.0


@_jit
def _line_r(rref: float, ra: float, sa: float, rm: float, sm: float, t: float, xi: float) -> float:
    """Resistance line of the whole wire (leads included) at node state (t, xi), ohm."""
    d = t - rref
    return xi * (ra + sa * d) + (1.0 - xi) * (rm + sm * d)


@_jit
def _node_r(P: np.ndarray, w: int, t: float, xi: float) -> float:
    return _line_r(P[w, P_RREF], P[w, P_RA], P[w, P_SA], P[w, P_RM], P[w, P_SM], t, xi)


@_jit
def _lead_rf(rlead: float, alead: float, rref: float, ge: float, e0: float, e1: float) -> float:
    """Lead resistance at end-node temperatures ``e0``, ``e1`` (plain floats: see the note
    above :func:`_xh`)."""
    if ge > 0.0:
        te = 0.5 * (e0 + e1)
    else:
        te = rref
    return rlead * (1.0 + alead * (te - rref))


@_jit
def _lead_r(P: np.ndarray, E: np.ndarray, w: int) -> float:
    return _lead_rf(P[w, P_RLEAD], P[w, P_ALEAD], P[w, P_RREF], P[w, P_GE], E[w, 0], E[w, 1])


@_jit
def _outputs(P: np.ndarray, S: np.ndarray, E: np.ndarray, OUT: np.ndarray, w: int) -> None:
    """Tap resistance, mean T, mean xi, free contraction (m), hottest node (into ``OUT[w]``)."""
    nn = int(P[w, P_NN])
    rl0 = P[w, P_RLEAD]
    rsum = 0.0
    tsum = 0.0
    xsum = 0.0
    exp = 0.0
    tmax = -1e300
    amb = P[w, P_AMB]
    alm = P[w, P_ALM]
    ala = P[w, P_ALA]
    # a graded wire weighs each node by its length (S_WK, summing to 1); the uniform one
    # sums and divides by nn (wk = 1.0 changes no bit)
    graded = P[w, P_GRADED] != 0.0
    wk = 1.0
    for k in range(nn):
        t = S[w, k, S_T]
        xi = S[w, k, S_XI]
        if graded:
            wk = S[w, k, S_WK]
        rsum += wk * (_node_r(P, w, t, xi) - rl0)
        tsum += wk * t
        xsum += wk * xi
        exp += wk * ((alm * (1.0 - xi) + ala * xi) * (t - amb))
        if t > tmax:
            tmax = t
    inv = 1.0 if graded else 1.0 / nn
    if nn == 1 and P[w, P_ALEAD] == 0.0:
        OUT[w, O_R] = _node_r(P, w, S[w, 0, S_T], S[w, 0, S_XI])  # the lumped form, to the last bit
    else:
        OUT[w, O_R] = rsum * inv + _lead_r(P, E, w)
    OUT[w, O_T] = tsum * inv
    OUT[w, O_XI] = xsum * inv
    OUT[w, O_U] = P[w, P_STROKE] * xsum * inv - P[w, P_LEN] * exp * inv
    OUT[w, O_TMAX] = tmax


@_jit
def advance_wire(
    P: np.ndarray,
    S: np.ndarray,
    E: np.ndarray,
    OUT: np.ndarray,
    w: int,
    dt: float,
    duty: float,
) -> None:
    """Integrate wire ``w`` ``dt`` seconds at MOSFET on-fraction ``duty``.

    Explicit Euler in steps of at most ``P_SUB``: the heat of each node over a
    step (Joule heat of its share of the wire resistance, convection, axial
    conduction from the start-of-step temperatures) is split between sensible
    and latent heat by the enthalpy root; the end nodes take the lead/contact
    heat and conduct to the frame. Each node's heat capacity, latent heat,
    surface, Joule share and conductances are its own (``S_CAPK`` .. ``S_GR``,
    from its length); the outputs are length-weighted on a graded wire.
    :func:`step_wires` runs a wire of one node without end nodes (the lumped
    model) through its own copy of this loop with the node loop and the
    conduction terms taken out; the results are the same to the last bit.
    """
    nn = int(P[w, P_NN])
    ge = P[w, P_GE]
    ends = ge > 0.0
    sub = P[w, P_SUB]
    n = 1 if dt <= sub else int(math.ceil(dt / sub))
    h = dt / n
    amb = P[w, P_AMB]
    h0 = P[w, P_H0]
    hs = P[w, P_HS]
    hmin = P[w, P_HMIN]
    rl0 = P[w, P_RLEAD]
    a_s = P[w, P_AS]
    a_f = P[w, P_AF]
    mf = P[w, P_MF]
    rref = P[w, P_RREF]
    ra = P[w, P_RA]
    sa = P[w, P_SA]
    rm = P[w, P_RM]
    sm = P[w, P_SM]
    alm = P[w, P_ALM]
    ala = P[w, P_ALA]
    alead = P[w, P_ALEAD]
    graded = P[w, P_GRADED] != 0.0
    for _ in range(n):
        r_tap = OUT[w, O_R]
        i = P[w, P_V] / (r_tap + P[w, P_RS])
        i2d = duty * i * i
        e0 = 0.0
        e1 = 0.0
        p_lead = 0.0
        q0 = 0.0
        q1 = 0.0
        if ends:
            e0 = E[w, 0]
            e1 = E[w, 1]
            p_lead = i2d * _lead_rf(rl0, alead, rref, ge, e0, e1) * P[w, P_LEADHEAT] * 0.5
            q0 = ge * (S[w, 0, S_T] - e0)
            q1 = ge * (S[w, nn - 1, S_T] - e1)
        t_left = 0.0  # start-of-step temperature of node k - 1
        g_left = 0.0  # conductance between node k - 1 and node k
        for k in range(nn):
            t = S[w, k, S_T]
            # the node's own constants (S_CAPK .. S_GR: on the uniform mesh P_CAP, P_LM,
            # P_AREA, 1 / nn and P_GN, the same bits)
            cap = S[w, k, S_CAPK]
            lm = S[w, k, S_LMK]
            g_right = S[w, k, S_GR]
            pk = i2d * (_line_r(rref, ra, sa, rm, sm, t, S[w, k, S_XI]) - rl0) * S[w, k, S_WK]
            dtk = t - amb
            hc = h0 + hs * dtk
            if hc < hmin:
                hc = hmin
            if nn > 1 or ends:
                cond = 0.0
                if k > 0:
                    cond += g_left * (t_left - t)
                if k < nn - 1:
                    cond += g_right * (S[w, k + 1, S_T] - t)
                if ends:
                    if k == 0:
                        cond -= q0
                    if k == nn - 1:
                        cond -= q1
                ek = h * (pk - hc * S[w, k, S_AREAK] * dtk + cond)
            else:
                ek = h * (pk - hc * S[w, k, S_AREAK] * dtk)
            t_left = t
            g_left = g_right
            t1 = t + ek / cap
            # a cooling step of a node engaged on heating starts its cooling loop first
            cooling = t1 < t if (lm > 0.0 and t1 != t) else False
            if t1 < t and S[w, k, S_ENG] != 0.0:
                _new_loop(P, S, w, k, t, S[w, k, S_XI])
                S[w, k, S_ENG] = 0.0
            xi = S[w, k, S_XI]
            mseff = S[w, k, S_MSEFF]
            top = S[w, k, S_XITOP]
            dk = S[w, k, S_SHIFT]
            a_sk = a_s + dk
            a_fk = a_f + dk
            mfk = mf + dk
            known = False
            xh1 = 0.0
            tg1 = 0.0
            if lm > 0.0 and t1 != t:
                t1, known, xh1, tg1 = _enthalpy_root(
                    a_sk, a_fk, mfk, mseff, top, xi, t, t1, ek, cap, lm, not cooling
                )
            xi, eng, stage = _update(
                a_sk,
                a_fk,
                mfk,
                t,
                xi,
                S[w, k, S_ENG],
                S[w, k, S_STAGE],
                S[w, k, S_TI],
                S[w, k, S_XIR],
                S[w, k, S_J],
                S[w, k, S_TII],
                mseff,
                top,
                t1,
                known,
                xh1,
                tg1,
            )
            S[w, k, S_T] = t1
            S[w, k, S_XI] = xi
            S[w, k, S_ENG] = eng
            S[w, k, S_STAGE] = stage
        if ends:
            ce = P[w, P_CE]
            gf = P[w, P_GF]
            E[w, 0] = e0 + h * (p_lead + q0 - gf * (e0 - amb)) / ce
            E[w, 1] = e1 + h * (p_lead + q1 - gf * (e1 - amb)) / ce
        # _outputs written out (the same operations in the same order): a call that
        # takes the four arrays costs their reference counts every step
        rsum = 0.0
        tsum = 0.0
        xsum = 0.0
        exp = 0.0
        tmax = -1e300
        wo = 1.0
        for k in range(nn):
            t = S[w, k, S_T]
            xi = S[w, k, S_XI]
            if graded:
                wo = S[w, k, S_WK]
            rsum += wo * (_line_r(rref, ra, sa, rm, sm, t, xi) - rl0)
            tsum += wo * t
            xsum += wo * xi
            exp += wo * ((alm * (1.0 - xi) + ala * xi) * (t - amb))
            if t > tmax:
                tmax = t
        inv = 1.0 if graded else 1.0 / nn
        if nn == 1 and alead == 0.0:
            OUT[w, O_R] = _line_r(rref, ra, sa, rm, sm, S[w, 0, S_T], S[w, 0, S_XI])
        else:
            OUT[w, O_R] = rsum * inv + _lead_rf(rl0, alead, rref, ge, E[w, 0], E[w, 1])
        OUT[w, O_T] = tsum * inv
        OUT[w, O_XI] = xsum * inv
        OUT[w, O_U] = P[w, P_STROKE] * xsum * inv - P[w, P_LEN] * exp * inv
        OUT[w, O_TMAX] = tmax


@_jit
def step_wires(
    P: np.ndarray, S: np.ndarray, E: np.ndarray, OUT: np.ndarray, dt: float, duties: np.ndarray
) -> None:
    """Advance every wire ``dt`` seconds, wire w at on-fraction ``duties[w]`` (clipped to [0, 1])."""
    _step_range(P, S, E, OUT, dt, duties, 0, P.shape[0])


@_jit
def _step_range(
    P: np.ndarray,
    S: np.ndarray,
    E: np.ndarray,
    OUT: np.ndarray,
    dt: float,
    duties: np.ndarray,
    w0: int,
    w1: int,
) -> None:
    """Advance wires ``w0 .. w1 - 1`` (see :func:`step_wires`).

    A wire of one node without end nodes (the lumped model of eq. 6-1) runs
    here, the loop of :func:`advance_wire` with its node loop and conduction
    terms taken out: the Joule heat uses the tap resistance ``OUT[w, O_R]``
    (for one node without ends it *is* the node's resistance line, see
    :func:`_outputs`) and the outputs are :func:`_outputs`' sums over one node
    written out, keeping every operation that can change a bit (``0.0 + x``)
    and dropping only multiplications by ``1 / nn = 1.0``.
    """
    for w in range(w0, w1):
        d = duties[w]
        d = 0.0 if d < 0.0 else (1.0 if d > 1.0 else d)
        if not (P[w, P_NN] == 1.0 and P[w, P_GE] == 0.0 and P[w, P_ALEAD] == 0.0):
            advance_wire(P, S, E, OUT, w, dt, d)
            continue
        sub = P[w, P_SUB]
        n = 1 if dt <= sub else int(math.ceil(dt / sub))
        h = dt / n
        cap = P[w, P_CAP]
        lm = P[w, P_LM]
        amb = P[w, P_AMB]
        h0 = P[w, P_H0]
        hs = P[w, P_HS]
        hmin = P[w, P_HMIN]
        area = P[w, P_AREA]
        rl0 = P[w, P_RLEAD]
        v = P[w, P_V]
        rs = P[w, P_RS]
        a_s = P[w, P_AS]
        a_f = P[w, P_AF]
        mf = P[w, P_MF]
        rref = P[w, P_RREF]
        ra = P[w, P_RA]
        sa = P[w, P_SA]
        rm = P[w, P_RM]
        sm = P[w, P_SM]
        r = OUT[w, O_R]
        t = S[w, 0, S_T]
        xi = S[w, 0, S_XI]
        for _ in range(n):
            i = v / (r + rs)
            pk = d * i * i * (r - rl0)
            dtk = t - amb
            hc = h0 + hs * dtk
            if hc < hmin:
                hc = hmin
            ek = h * (pk - hc * area * dtk)
            t1 = t + ek / cap
            cooling = t1 < t if (lm > 0.0 and t1 != t) else False
            if t1 < t and S[w, 0, S_ENG] != 0.0:
                _new_loop(P, S, w, 0, t, xi)
                S[w, 0, S_ENG] = 0.0
            mseff = S[w, 0, S_MSEFF]
            top = S[w, 0, S_XITOP]
            known = False
            xh1 = 0.0
            tg1 = 0.0
            if lm > 0.0 and t1 != t:
                t1, known, xh1, tg1 = _enthalpy_root(
                    a_s, a_f, mf, mseff, top, xi, t, t1, ek, cap, lm, not cooling
                )
            xi, eng, stage = _update(
                a_s,
                a_f,
                mf,
                t,
                xi,
                S[w, 0, S_ENG],
                S[w, 0, S_STAGE],
                S[w, 0, S_TI],
                S[w, 0, S_XIR],
                S[w, 0, S_J],
                S[w, 0, S_TII],
                mseff,
                top,
                t1,
                known,
                xh1,
                tg1,
            )
            t = t1
            S[w, 0, S_T] = t
            S[w, 0, S_XI] = xi
            S[w, 0, S_ENG] = eng
            S[w, 0, S_STAGE] = stage
            r = _line_r(rref, ra, sa, rm, sm, t, xi)
        xsum = 0.0 + xi
        exp = 0.0 + (P[w, P_ALM] * (1.0 - xi) + P[w, P_ALA] * xi) * (t - amb)
        OUT[w, O_R] = r
        OUT[w, O_T] = 0.0 + t
        OUT[w, O_XI] = xsum
        OUT[w, O_U] = P[w, P_STROKE] * xsum - P[w, P_LEN] * exp
        OUT[w, O_TMAX] = t if t > -1e300 else -1e300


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


@_pjit
def run_wires_threads(
    P: np.ndarray,
    S: np.ndarray,
    E: np.ndarray,
    OUT: np.ndarray,
    dt: float,
    duties: np.ndarray,
    every: int,
    rec: np.ndarray,
    block: int,
) -> None:
    """:func:`run_wires` with the wires split into blocks of ``block`` run on numba's threads.

    The wires are independent, so each block's time loop runs on its own, on as many
    threads as numba has (``NUMBA_NUM_THREADS``, default the core count); every wire's
    numbers are those of :func:`run_wires` to the last bit (tested). For large batches
    (the benchmarks); the rig and the fit step their wires with one thread.
    """
    nw = P.shape[0]
    nb = (nw + block - 1) // block
    for b in prange(nb):
        w0 = b * block
        w1 = min(nw, w0 + block)
        for i in range(duties.shape[0]):
            _step_range(P, S, E, OUT, dt, duties[i], w0, w1)
            if every > 0 and (i + 1) % every == 0:
                j = (i + 1) // every - 1
                if j < rec.shape[0]:
                    for w in range(w0, w1):
                        for q in range(OUT.shape[1]):
                            rec[j, w, q] = OUT[w, q]


@_gjit
def settle_wire(
    p: np.ndarray, s: np.ndarray, e: np.ndarray, out: np.ndarray, steps: int, dt: float,
    duty: float
) -> None:
    """One wire (rows as :func:`replay_wire`'s) idled ``steps`` steps of ``dt`` at ``duty``:
    :func:`replay_wire`'s settle on its own (the same steps, so the same numbers)."""
    P = p.reshape((1, p.shape[0]))
    S = s.reshape((1, s.shape[0], s.shape[1]))
    E = e.reshape((1, e.shape[0]))
    OUT = out.reshape((1, out.shape[0]))
    d1 = np.empty(1)
    for _ in range(steps):
        d1[0] = duty
        step_wires(P, S, E, OUT, dt, d1)


@_gjit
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
    """The fit's replay of one run (smarig.fit.replay): settle, then sample i before step i.

    ``p, s, e, out`` are one wire's rows (``P[w]``, ...) of C-contiguous arrays. Compiled
    without the GIL: several threads may replay at once (each on its own arrays).
    """
    settle_wire(p, s, e, out, settle_steps, settle_dt, settle_duty)
    P = p.reshape((1, p.shape[0]))
    S = s.reshape((1, s.shape[0], s.shape[1]))
    E = e.reshape((1, e.shape[0]))
    OUT = out.reshape((1, out.shape[0]))
    d1 = np.empty(1)
    n = disp_m.shape[0]
    for i in range(n):
        xi = OUT[0, O_XI]
        disp_m[i] = (OUT[0, O_U] - f0 * cd * xi) / (1.0 + k_spring * (c0 + cd * xi))
        r_ohm[i] = OUT[0, O_R]
        temp[i] = OUT[0, O_T]
        xis[i] = xi
        if i < n - 1:
            d1[0] = duties[i]
            step_wires(P, S, E, OUT, dts[i], d1)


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
    graded = nn > 1 and wire.node_grading != 1.0
    p[P_GRADED] = 1.0 if graded else 0.0
    # end node to the middle of the first wire node (half a node of wire), in series
    # with the crimp's own contact conductance
    if ends:
        dx0 = wire.length_m * node_lengths(nn, wire.node_grading)[0] if graded else dx
        g_half = wire.conductivity_w_mk * wire.area_m2 / (0.5 * dx0)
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
    p[P_SPREAD] = wire.ttr_spread_k
    return p


def node_lengths(nn: int, grading: float = 1.0) -> np.ndarray:
    """Length of each of ``nn`` wire nodes as a fraction of the wire (they sum to 1).

    Node k's length is proportional to ``grading ** min(k, nn - 1 - k)``: a
    geometric growth from both ends to the middle, symmetric about it. 1.0:
    equal nodes.
    """
    if nn <= 1 or grading == 1.0:
        return np.full(nn, 1.0 / nn)
    k = np.arange(nn)
    raw = float(grading) ** np.minimum(k, nn - 1 - k)
    return np.asarray(raw / raw.sum(), dtype=float)


def _golden_order(nn: int) -> np.ndarray:
    """m = (a k) mod nn, a the integer nearest 0.618 nn coprime to nn (a golden-ratio stride)."""
    a = max(1, int(round(0.6180339887498949 * nn)))
    while math.gcd(a, nn) != 1:
        a += 1
    return (a * np.arange(nn)) % nn


def node_shifts(nn: int, spread_k: float, grading: float = 1.0) -> np.ndarray:
    """Transformation-temperature offset of each of ``nn`` nodes, K.

    Equal nodes (``grading`` 1.0): the offsets are the evenly spaced values spread
    (-1 + (2 m + 1) / nn), m = 0 .. nn - 1 (mean 0, uniform over +-spread), put on
    the nodes in the order m = (a k) mod nn with a the integer nearest 0.618 nn that
    is coprime to nn (a golden-ratio stride): neighbouring nodes get unrelated
    offsets, so the spread is not tied to the ends' cooling. A one-node wire has none.

    Graded nodes (:func:`node_lengths`): the same order m, but node m's offset
    covers a share of [-spread, +spread] equal to its share of the wire's length,
    the nodes laid along it in the order of m; its offset is the middle of its
    share. By length the offsets then tile the uniform distribution: their
    length-weighted mean is 0, and the length of wire whose offset lies below any
    share boundary is the uniform's (for equal nodes this is the formula above).
    """
    out = np.zeros(nn)
    if nn <= 1 or spread_k == 0.0:
        return out
    order = _golden_order(nn)
    if grading == 1.0:
        for k in range(nn):
            m = order[k]
            out[k] = spread_k * (-1.0 + (2.0 * m + 1.0) / nn)
        return out
    f = node_lengths(nn, grading)
    by_m = np.argsort(order)  # by_m[m] = the node with order m
    below = np.concatenate(([0.0], np.cumsum(f[by_m])[:-1]))  # wire share laid before node m
    out[by_m] = spread_k * (-1.0 + 2.0 * below + f[by_m])
    return out


def init_state(
    wire: Any, P: np.ndarray, S: np.ndarray, E: np.ndarray, OUT: np.ndarray, w: int
) -> None:
    """Rest state of wire ``w`` at its ambient (xi0 clipped to the envelope), as the kinetics' PhaseState."""
    nn = int(P[w, P_NN])
    t0 = wire.ambient_c
    graded = P[w, P_GRADED] != 0.0
    grading = wire.node_grading if graded else 1.0
    shifts = node_shifts(nn, wire.ttr_spread_k, grading)
    f = node_lengths(nn, grading)
    ka = wire.conductivity_w_mk * wire.area_m2
    for k in range(nn):
        if graded:
            S[w, k, S_CAPK] = wire.heat_capacity_j_k * f[k]
            S[w, k, S_LMK] = wire.latent_heat_j_kg * wire.mass_kg * f[k]
            S[w, k, S_AREAK] = wire.surface_m2 * f[k]
            S[w, k, S_WK] = f[k]
            # to the next node through the wire between their centres
            S[w, k, S_GR] = ka / (0.5 * (f[k] + f[k + 1]) * wire.length_m) if k < nn - 1 else 0.0
        else:  # the uniform mesh's scalars, bit for bit
            S[w, k, S_CAPK] = P[w, P_CAP]
            S[w, k, S_LMK] = P[w, P_LM]
            S[w, k, S_AREAK] = P[w, P_AREA]
            S[w, k, S_WK] = 1.0 / nn
            S[w, k, S_GR] = P[w, P_GN] if k < nn - 1 else 0.0
        d = shifts[k]
        lo = _cosf((t0 - d - wire.as_c) / (wire.af_c - wire.as_c))
        hi = _cosf((t0 - d - wire.mf_c) / (wire.ms_c - wire.mf_c))
        xi = min(max(wire.xi0, lo), hi)
        S[w, k, S_SHIFT] = d
        S[w, k, S_T] = t0
        S[w, k, S_XI] = xi
        S[w, k, S_ENG] = 0.0
        S[w, k, S_STAGE] = DECREASE
        S[w, k, S_TI] = t0
        S[w, k, S_XIR] = xi
        S[w, k, S_J] = 0.0
        S[w, k, S_TII] = t0
        S[w, k, S_MSEFF] = wire.ms_c + d
        S[w, k, S_XITOP] = xi if xi > 0.0 else 1.0
    E[w, 0] = E[w, 1] = t0
    _outputs(P, S, E, OUT, w)


#: Hottest wire the stability check of :func:`check_step` allows for, °C: far above the
#: heat budget's 120 °C, where h(T) (rising with T) makes the nodes' time constants shortest.
STABLE_TO_C = 300.0


def check_step(wire: Any, P: np.ndarray, S: np.ndarray, w: int) -> None:
    """Raise PlantError when the explicit step is too long for wire ``w``'s fastest node.

    Each substep is explicit Euler, stable and free of oscillation while it is
    shorter than every node's thermal time constant C_k / (h A_k + its
    conductances) (h at :data:`STABLE_TO_C`) and every end node's C_e / (G_e + G_f).
    The shipped wires are far inside it (about 2 s for the shortest graded node,
    10 s for the ends, against the 50 ms step); parameters far outside a wire's
    (a crimp of 1e-12 J/K, h0 of 1e9 W/(m^2 K)) would otherwise give nan or
    oscillating temperatures with no error.
    """
    from smarig.errors import PlantError

    sub = float(P[w, P_SUB])
    nn = int(P[w, P_NN])
    ge = float(P[w, P_GE])
    h = float(P[w, P_H0]) + float(P[w, P_HS]) * max(STABLE_TO_C - float(P[w, P_AMB]), 0.0)
    worst, where = math.inf, ""
    for k in range(nn):
        g = h * S[w, k, S_AREAK] + S[w, k, S_GR] + (S[w, k - 1, S_GR] if k > 0 else 0.0)
        if ge > 0.0 and k in (0, nn - 1):
            g += ge * (2.0 if nn == 1 else 1.0)
        tau = S[w, k, S_CAPK] / g
        if tau < worst:
            worst, where = tau, f"wire node {k}"
    if ge > 0.0:
        tau = float(P[w, P_CE]) / (ge + float(P[w, P_GF]))
        if tau < worst:
            worst, where = tau, "end node (crimp and clamp)"
    if not worst >= sub:
        raise PlantError(
            f"{wire.name}: the plant's integration step of {sub * 1e3:g} ms is longer than "
            f"the wire's fastest thermal time constant, {worst:.3g} s ({where}; h at "
            f"{STABLE_TO_C:g} °C): its temperatures would oscillate or run to nan. Check the "
            "wire's heat capacities (diameter_m, length_m, density_kg_m3, specific_heat_j_kgk, "
            "end_heat_capacity_j_k), h0_w_m2k / h_slope_w_m2k2 and the conductances "
            "(conductivity_w_mk, n_nodes, end_contact_w_k, end_frame_w_k), or lower the "
            "step (RigParams.max_substep_s; sim://?substep_ms=)"
        )


def build(wires: Any, rig: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(P, S, E, OUT) arrays for ``wires`` (WireParams sequence) in circuit ``rig``.

    Raises PlantError for a wire the explicit step cannot integrate (:func:`check_step`).
    """
    n = len(wires)
    nmax = max(int(w.n_nodes) for w in wires)
    P = np.empty((n, NP))
    S = np.zeros((n, nmax, NS))
    E = np.zeros((n, 2))
    OUT = np.zeros((n, NO))
    for k, w in enumerate(wires):
        P[k] = pack(w, rig)
        init_state(w, P, S, E, OUT, k)
        check_step(w, P, S, k)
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
