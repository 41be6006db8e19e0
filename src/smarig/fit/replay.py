"""Replay a recorded run's heating input through the plant and return what the sensors would see.

The plant is one wire of :class:`smarig.plant.Rig` (the compiled kernel of
:mod:`smarig.plant.kernel` and the series mechanics), noise off. The plant first idles
``FitData.settle_s`` at the pulse-only duty (the bench streams before a run);
sample i of the replay is then the state at frame time t_i (the firmware reads the taps and
the laser at the tick, before that tick's pulse heats the wire); the plant
then steps to t_i+1 with ``FitData.duty_eff[i]``. The whole time loop runs in
the kernel (:func:`smarig.plant.kernel.replay_wire`), the same code the rig steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from smarig.fit.data import FitData
from smarig.plant import WireParams


@dataclass(frozen=True)
class Replay:
    """Model output at the frame times of one run.

    Attributes
    ----------
    disp_mm : (n,) ndarray, mm
        Displacement relative to the state at the first frame.
    r_ohm : (n,) ndarray, ohm
        Tap-to-tap resistance (what eq. 3-1 measures).
    temperature_c : (n,) ndarray, °C
        Hidden wire temperature (for reports only).
    xi : (n,) ndarray
        Austenite fraction (for reports only).
    """

    disp_mm: np.ndarray
    r_ohm: np.ndarray
    temperature_c: np.ndarray
    xi: np.ndarray


# A settled state: (S, E, OUT) after the settle, keyed by everything the settle depends on.
Settled = dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]]


def replay(
    wire: WireParams, data: FitData, *, full: bool = False, settled: Settled | None = None
) -> Replay:
    """Replay ``data``'s duties through a one-wire rig made of ``wire`` at the run's ambient.

    Runs the kernel's replay loop with the one-wire series output of the rig's
    mechanics: the same numbers as ``Rig.step`` / ``Rig.displacement_mm``
    (tests/fit holds them to 1e-9 mm).

    Parameters
    ----------
    wire : WireParams
        Wire to simulate (its ``ambient_c`` is replaced by the run's).
    data : FitData
    full : bool
        Also record temperature and austenite fraction.
    settled : dict, optional
        Settled states already worked out (filled in here): runs whose settle is the same
        (the same wire, circuit, ambient, idle time, period and duty, as two runs of one
        session often are) settle once. The state after the settle is the same numbers
        either way, so is the replay.
    """
    from smarig.plant import kernel  # lazy: numba loads on the first replay

    w = wire if wire.ambient_c == data.ambient_c else replace(wire, ambient_c=data.ambient_c)
    P, S, E, OUT = kernel.build([w], data.rig)
    n = data.n
    disp = np.empty(n)
    r = np.empty(n)
    temp = np.empty(n)
    xis = np.empty(n)
    dts, duties, settle_steps, period = data.replay_steps
    k, f0 = data.rig.spring_n_per_m, data.rig.pretension_n
    c0 = w.length_m / (w.area_m2 * w.youngs_m_pa)
    cd = w.length_m / w.area_m2 * (1.0 / w.youngs_a_pa - 1.0 / w.youngs_m_pa)
    if settled is not None and settle_steps > 0:
        key = b"".join(
            (P.tobytes(), S.tobytes(), E.tobytes(), OUT.tobytes(),
             np.array([settle_steps, period, data.settle_duty], dtype=float).tobytes())
        )
        hit = settled.get(key)
        if hit is None:
            kernel.settle_wire(P[0], S[0], E[0], OUT[0], settle_steps, period,
                               float(data.settle_duty))
            settled[key] = (S.copy(), E.copy(), OUT.copy())
        else:
            S[...], E[...], OUT[...] = hit
        settle_steps = 0
    kernel.replay_wire(
        P[0],
        S[0],
        E[0],
        OUT[0],
        settle_steps,
        period,
        float(data.settle_duty),
        dts,
        duties,
        c0,
        cd,
        k,
        f0,
        disp,
        r,
        temp,
        xis,
    )
    disp *= 1e3
    disp -= disp[0]
    return Replay(disp, r, temp if full else np.empty(0), xis if full else np.empty(0))


def replay_many(
    wires: Sequence[WireParams], data: FitData, settled: Settled | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Replay several parameter sets on one run: (disp_mm, r_ohm), each of shape (len(wires), n)."""
    out_d = np.empty((len(wires), data.n))
    out_r = np.empty((len(wires), data.n))
    for k, w in enumerate(wires):
        rp = replay(w, data, settled=settled)
        out_d[k] = rp.disp_mm
        out_r[k] = rp.r_ohm
    return out_d, out_r


def replay_runs(
    wires: Sequence[WireParams], runs: Sequence[FitData]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`replay_many` of each run, the runs whose settle is the same settling once."""
    settled: Settled = {}
    return [replay_many(wires, d, settled) for d in runs]
