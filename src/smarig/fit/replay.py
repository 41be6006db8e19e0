"""Replay a recorded run's heating input through the plant and return what the sensors would see.

The plant is the one-wire :class:`smarig.plant.Rig` (its WireSim and series mechanics), noise off. The plant first idles
``FitData.settle_s`` at the pulse-only duty (the bench streams before a run);
sample i of the replay is then the state at frame time t_i (the firmware reads the taps and
the laser at the tick, before that tick's pulse heats the wire); the plant
then steps to t_i+1 with ``FitData.duty_eff[i]``.

The wire steps in plain floats, about 2-3 µs per 50 ms sample, so a 1000 s
run replays in about 0.05 s; a finite-difference Jacobian of
a dozen parameters is a dozen replays (:func:`replay_many`). The vectorised
batch plant (smarig.plant.batch) was measured at about 0.7 ms per step for 15
parameter sets, against 15 x 2.5 µs here: it pays off only for far more sets.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from smarig.fit.data import FitData
from smarig.plant import WireParams
from smarig.plant.rig import WireSim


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

    Steps :class:`smarig.plant.rig.WireSim` (the Rig's per-wire thermal, kinetic and
    resistance state) directly and evaluates the one-wire series output of
    :mod:`smarig.plant.mechanics` inline: the same numbers as ``Rig.step`` /
    ``Rig.displacement_mm`` (tests/fit holds them to 1e-9 mm) at a fifth of the cost.

    Parameters
    ----------
    wire : WireParams
        Wire to simulate (its ``ambient_c`` is replaced by the run's).
    data : FitData
    full : bool
        Also record temperature and austenite fraction.
    """
    w = wire if wire.ambient_c == data.ambient_c else replace(wire, ambient_c=data.ambient_c)
    sim = WireSim(w, data.rig)
    n = data.n
    disp = np.empty(n)
    r = np.empty(n)
    temp = np.empty(n)
    xis = np.empty(n)
    # Whole microseconds, as the device clock: a recorded 0.05 s interval that comes out as
    # 0.0500000001 s from the float times would otherwise be split into two Euler substeps.
    dts = (np.round(np.diff(data.t_s) * 1e6) / 1e6).tolist()
    duties = data.duty_eff.tolist()
    phase = sim.phase
    advance = sim.advance
    k, f0 = data.rig.spring_n_per_m, data.rig.pretension_n
    c0 = w.length_m / (w.area_m2 * w.youngs_m_pa)
    cd = w.length_m / w.area_m2 * (1.0 / w.youngs_a_pa - 1.0 / w.youngs_m_pa)
    stroke, length, amb = w.stroke_m, w.length_m, w.ambient_c
    am, aa = w.alpha_m_per_k, w.alpha_a_per_k
    if data.settle_s > 0.0:
        period = float(np.median(dts)) if dts else 0.05
        for _ in range(int(round(data.settle_s / period))):
            advance(period, data.settle_duty)
    for i in range(n):
        xi = phase.xi
        t = sim.t_c
        u = stroke * xi - length * (am * (1.0 - xi) + aa * xi) * (t - amb)
        disp[i] = (u - f0 * cd * xi) / (1.0 + k * (c0 + cd * xi)) * 1e3
        r[i] = sim.r_ohm
        temp[i] = t
        xis[i] = xi
        if i < n - 1:
            d = duties[i]
            advance(dts[i], 0.0 if d < 0.0 else (1.0 if d > 1.0 else d))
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
