"""The plant model run backwards: which duty gives which displacement (compiled).

Used by the model-based tracker (:mod:`smarig.control.tracking`): the wire's
state is copied, the copy advanced with the kernel's own step
(:func:`smarig.plant.kernel.advance_wire`) at a trial duty, and the trial duty
is bisected until the copy's displacement after the horizon meets the target.
Because the copy follows the model's kinetics, the answer is the duty on the
*current* branch of the hysteresis (heating curve, increase stage,
maintaining stage, the loop's own cooling curve below MS_i).

Displacement is the series mechanics of :class:`smarig.plant.Rig` for one moving
wire, with the compliance of the other (idle) wires of the rig added:
``D = (U - f0 cd xi) / (1 + k (c0 + c_idle + cd xi))`` (m).
"""

from __future__ import annotations

import numpy as np

from smarig.plant import kernel
from smarig.plant.kernel import O_U, O_XI, _jit, advance_wire

#: Coarse duty grid of :func:`duty_for` before the bisection.
GRID = 8


@_jit
def disp_m(out: np.ndarray, mech: np.ndarray) -> float:
    """Output displacement (m) of the wire's outputs; ``mech`` = (c0, cd, k, f0, c_idle)."""
    xi = out[O_XI]
    return (out[O_U] - mech[3] * mech[1] * xi) / (
        1.0 + mech[2] * (mech[0] + mech[4] + mech[1] * xi)
    )


@_jit
def predict(
    p: np.ndarray,
    s: np.ndarray,
    e: np.ndarray,
    out: np.ndarray,
    horizon_s: float,
    duty: float,
    mech: np.ndarray,
    s2: np.ndarray,
    e2: np.ndarray,
    out2: np.ndarray,
) -> float:
    """Displacement (m) after ``horizon_s`` at ``duty`` from a copy of (s, e, out)."""
    s2[:] = s
    e2[:] = e
    out2[:] = out
    # the kernel steps wire w of batch arrays: the single wire as a batch of one (views)
    advance_wire(
        p.reshape((1, p.shape[0])),
        s2.reshape((1, s2.shape[0], s2.shape[1])),
        e2.reshape((1, e2.shape[0])),
        out2.reshape((1, out2.shape[0])),
        0,
        horizon_s,
        duty,
    )
    return disp_m(out2, mech)


@_jit
def duty_for(
    p: np.ndarray,
    s: np.ndarray,
    e: np.ndarray,
    out: np.ndarray,
    horizon_s: float,
    target_m: float,
    lo: float,
    hi: float,
    iters: int,
    mech: np.ndarray,
    s2: np.ndarray,
    e2: np.ndarray,
    out2: np.ndarray,
) -> float:
    """Duty in [lo, hi] whose constant application for ``horizon_s`` brings the model's
    displacement to ``target_m``.

    The displacement after the horizon is not monotone in the duty everywhere: with
    the fraction on a flat branch (maintaining stage, or cooling above the loop's
    MS_i) heating only expands the wire thermally, so full duty can give a little
    less than a middle one. So: ``lo`` if even ``lo`` reaches the target (the heater
    off is the fastest the wire can extend); else the lowest of ``GRID`` evenly
    spaced duties that reaches it, refined by ``iters`` bisections against the grid
    point below; if none does, ``hi`` (the target lies beyond the horizon's reach:
    heat at full, the transformation is still to come).
    """
    d_lo = predict(p, s, e, out, horizon_s, lo, mech, s2, e2, out2)
    if d_lo >= target_m:
        return lo
    a = lo
    for i in range(1, GRID + 1):
        b = lo + (hi - lo) * i / GRID
        db = predict(p, s, e, out, horizon_s, b, mech, s2, e2, out2)
        if db >= target_m:
            for _ in range(iters):
                m = 0.5 * (a + b)
                if predict(p, s, e, out, horizon_s, m, mech, s2, e2, out2) < target_m:
                    a = m
                else:
                    b = m
            return 0.5 * (a + b)
        a = b
    return hi


def warm_up() -> None:
    """Compile (or load from numba's cache) the functions above on a tiny wire."""
    from smarig.plant.params import SMA1, RigParams

    P, S, E, OUT = kernel.build([SMA1], RigParams())
    mech = np.array([1e-4, 0.0, 600.0, 3.0, 0.0])
    duty_for(P[0], S[0], E[0], OUT[0], 1.0, 1e-4, 0.0, 1.0, 2, mech,
             S[0].copy(), E[0].copy(), OUT[0].copy())


@_jit
def trajectory(
    p: np.ndarray,
    s: np.ndarray,
    e: np.ndarray,
    out: np.ndarray,
    step_s: float,
    duty: float,
    mech: np.ndarray,
    s2: np.ndarray,
    e2: np.ndarray,
    out2: np.ndarray,
    y: np.ndarray,
) -> None:
    """Displacements (m) ``y[j]`` after ``(j + 1) step_s`` at a constant ``duty``, from a
    copy of (s, e, out): the model's free-cooling (heater off) or full-heating curve
    from its present state, for the tracker's switching preview."""
    s2[:] = s
    e2[:] = e
    out2[:] = out
    p1 = p.reshape((1, p.shape[0]))
    s1 = s2.reshape((1, s2.shape[0], s2.shape[1]))
    e1 = e2.reshape((1, e2.shape[0]))
    o1 = out2.reshape((1, out2.shape[0]))
    for j in range(y.shape[0]):
        advance_wire(p1, s1, e1, o1, 0, step_s, duty)
        y[j] = disp_m(out2, mech)
