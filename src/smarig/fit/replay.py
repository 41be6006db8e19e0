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


def replay(wire: WireParams, data: FitData, *, full: bool = False) -> Replay:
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


def replay_many(wires: Sequence[WireParams], data: FitData) -> tuple[np.ndarray, np.ndarray]:
    """Replay several parameter sets on one run: (disp_mm, r_ohm), each of shape (len(wires), n)."""
    out_d = np.empty((len(wires), data.n))
    out_r = np.empty((len(wires), data.n))
    for k, w in enumerate(wires):
        rp = replay(w, data)
        out_d[k] = rp.disp_mm
        out_r[k] = rp.r_ohm
    return out_d, out_r
