"""Plant speed benchmarks (used by ``smarig bench``); wall-clock, so run them on a quiet machine.

- :func:`plant_speedup`: one two-wire rig stepped at 20 Hz the way the
  emulated firmware drives it (one step of 50 ms, then both wires' taps with
  the measurement pulse, the laser and the load cell, all through the ADC);
  simulated seconds per wall-clock second. Target: at least 1000.
- :func:`batch_wire_seconds_per_s`: :class:`~smarig.plant.batch.BatchWires`
  with ``n_wires`` wires stepped at 50 ms with varied duties; wire-seconds
  simulated per wall-clock second. Target: at least 300,000 with 1000 wires.

Both repeat the measurement and return the best of ``repeats`` (the least
disturbed by other processes).
"""

from __future__ import annotations

import time

import numpy as np

from smarig.plant.batch import BatchWires
from smarig.plant.rig import Rig


def plant_speedup(sim_s: float = 200.0, repeats: int = 3) -> float:
    """Simulated seconds per wall second of a two-wire rig at 20 Hz, sensor reads included."""
    dt = 0.05
    n = int(sim_s / dt)
    best = 0.0
    for _ in range(repeats):
        rig = Rig.from_presets(["sma1", "sma2"], seed=1, noise=True)
        adc = rig.adc
        t0 = time.perf_counter()
        for k in range(n):
            # a binary cycle on each wire in turn: 5 s on, 45 s off, plus the 1.1 ms pulse
            phase = (k * dt) % 100.0
            d1 = 1.0 if phase < 5.0 else 0.022
            d2 = 1.0 if 50.0 <= phase < 53.0 else 0.022
            rig.step(dt, (d1, d2))
            for w in (0, 1):
                v1, v2, v3 = rig.taps_volts(w, True)
                adc(v1), adc(v2), adc(v3)
            adc(rig.displacement_volts())
            adc(rig.load_volts())
        best = max(best, sim_s / (time.perf_counter() - t0))
    return best


def batch_wire_seconds_per_s(n_wires: int = 1000, sim_s: float = 50.0, repeats: int = 3) -> float:
    """Wire-seconds per wall second of the batch form with ``n_wires`` wires at 50 ms steps."""
    dt = 0.05
    n = int(sim_s / dt)
    duties = np.linspace(0.0, 1.0, n_wires)
    best = 0.0
    for _ in range(repeats):
        batch = BatchWires.from_preset("sma1", n_wires)
        t0 = time.perf_counter()
        for k in range(n):
            batch.step(dt, duties if (k // 100) % 2 == 0 else duties * 0.02)
        best = max(best, n_wires * sim_s / (time.perf_counter() - t0))
    return best
