"""Replay a recorded run's heating input through the plant and return what the sensors would see.

The plant is :class:`smarig.plant.Rig` with one wire, noise off. Sample i of
the replay is the state at frame time t_i (the firmware reads the taps and
the laser at the tick, before that tick's pulse heats the wire); the plant
then steps to t_i+1 with ``FitData.duty_eff[i]``.

The single-wire Rig steps in plain floats, about 2-4 µs per 50 ms sample, so
a 1000 s run replays in well under 0.1 s; a finite-difference Jacobian of
a dozen parameters is a dozen replays (:func:`replay_many`). The vectorised
batch plant pays off only for far more parameter sets than a fit uses.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from smarig.fit.data import FitData
from smarig.plant import Rig, WireParams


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

    Parameters
    ----------
    wire : WireParams
        Wire to simulate (its ``ambient_c`` is replaced by the run's).
    data : FitData
    full : bool
        Also record temperature and austenite fraction (slower).
    """
    w = wire if wire.ambient_c == data.ambient_c else replace(wire, ambient_c=data.ambient_c)
    rig = Rig([w], data.rig, seed=0, noise=False)
    n = data.n
    disp = np.empty(n)
    r = np.empty(n)
    temp = np.empty(n) if full else np.empty(0)
    xi = np.empty(n) if full else np.empty(0)
    dts = np.diff(data.t_s).tolist()
    duties = data.duty_eff.tolist()
    step = rig.step
    if full:
        truth = rig.truth
        for i in range(n):
            tr = truth()
            disp[i] = tr.displacement_mm
            r[i] = tr.r_ohm[0]
            temp[i] = tr.temperature_c[0]
            xi[i] = tr.xi[0]
            if i < n - 1:
                step(dts[i], (duties[i],))
    else:
        # Noise-free taps give eq. 3-1's resistance exactly; cheaper than truth() per sample.
        taps = rig.taps_volts
        rs = data.rig.r_shunt_ohm
        for i in range(n):
            disp[i] = rig.displacement_mm
            v1, v2, v3 = taps(0, True)
            r[i] = rs * (v1 - v2) / (v2 - v3)
            if i < n - 1:
                step(dts[i], (duties[i],))
    disp -= disp[0]
    return Replay(disp, r, temp, xi)


def replay_many(wires: Sequence[WireParams], data: FitData) -> tuple[np.ndarray, np.ndarray]:
    """Replay several parameter sets on one run: (disp_mm, r_ohm), each of shape (len(wires), n)."""
    out_d = np.empty((len(wires), data.n))
    out_r = np.empty((len(wires), data.n))
    for k, w in enumerate(wires):
        rp = replay(w, data)
        out_d[k] = rp.disp_mm
        out_r[k] = rp.r_ohm
    return out_d, out_r
