"""Plant speed benchmarks (used by ``smarig bench``); wall-clock, so run them on a quiet machine.

- :func:`plant_speedup`: one two-wire rig stepped at 20 Hz the way the
  emulated firmware drives it (one step of 50 ms from Python, then both
  wires' taps with the measurement pulse, the laser and the load cell, all
  through the ADC); simulated seconds per wall-clock second.
- :func:`rig_loop_speedup`: the same two-wire rig's physics with the time
  loop inside the kernel (no sensor reads); simulated seconds per wall second.
  Floor: 20,000. Keyword overrides change the node wires' fields (those with
  ``n_nodes`` > 1), e.g. :data:`GRADED_NODES`, the graded mesh of the node wires.
- :func:`batch_wire_seconds_per_s`: ``n_wires`` independent wires of one
  preset stepped at 50 ms with varied duties, the time loop inside the
  kernel; wire-seconds simulated per wall-clock second. Floor: 1e6 with 1000
  wires of the ``lumped`` preset.
- :func:`batch_wire_seconds_per_s_threads`: the same batch on all cores (numba's
  threads over blocks of wires; the same numbers to the last bit).

Each repeats the measurement and returns the best of ``repeats`` (the least
disturbed by other processes). The first call compiles the kernel (numba
caches it on disk); :func:`compile_time_s` measures that in a fresh process.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from typing import Any

import numpy as np

from smarig.plant.params import RIG_PRESETS, preset
from smarig.plant.rig import Rig

#: The graded mesh measured for the node wires (docs/simulator.md, Thermal): 12 nodes
#: growing 1.5x per node from each clamp, 3.4 mm at the clamps, 25.6 mm in the middle.
GRADED_NODES: dict[str, Any] = {"n_nodes": 12, "node_grading": 1.5}


def plant_speedup(
    sim_s: float = 200.0, repeats: int = 3, wires: tuple[str, ...] = ("sma1", "sma2")
) -> float:
    """Simulated seconds per wall second of a two-wire rig at 20 Hz, sensor reads included."""
    dt = 0.05
    n = int(sim_s / dt)
    best = 0.0
    for _ in range(repeats):
        rig = Rig.from_presets(list(wires), seed=1, noise=True)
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


def _schedule(n_steps: int, n_wires: int, dt: float) -> np.ndarray:
    """Binary cycles, staggered per wire: full duty 5 s of every 50 s, else the pulse's 0.022."""
    t = np.arange(n_steps)[:, None] * dt + np.linspace(0.0, 50.0, n_wires, endpoint=False)[None, :]
    return np.where((t % 50.0) < 5.0, 1.0, 0.022)


def _run(
    names: list[str],
    sim_s: float,
    repeats: int,
    block: int = 0,
    node_overrides: dict[str, Any] | None = None,
) -> float:
    """Best simulated seconds per wall second; ``block`` > 0: the wires in blocks of that
    many on numba's threads (:func:`smarig.plant.kernel.run_wires_threads`);
    ``node_overrides``: fields replaced in the wires of more than one node."""
    from smarig.plant import kernel

    dt = 0.05
    n = int(sim_s / dt)
    duties = _schedule(n, len(names), dt)
    wires = [preset(x) for x in names]
    if node_overrides:
        wires = [replace(w, **node_overrides) if w.n_nodes > 1 else w for w in wires]
    rig = RIG_PRESETS.get(names[0], RIG_PRESETS["sma1"])
    rec = np.empty((0, len(names), kernel.NO))
    best = 0.0
    for _ in range(repeats + 1):  # the first run compiles (or loads the cache)
        P, S, E, OUT = kernel.build(wires, rig)
        t0 = time.perf_counter()
        if block > 0:
            kernel.run_wires_threads(P, S, E, OUT, dt, duties, 0, rec, block)
        else:
            kernel.run_wires(P, S, E, OUT, dt, duties, 0, rec)
        best = max(best, sim_s / (time.perf_counter() - t0))
    return best


def rig_loop_speedup(
    wires: tuple[str, ...] = ("sma1", "sma2"),
    sim_s: float = 400.0,
    repeats: int = 3,
    **node_overrides: Any,
) -> float:
    """Simulated seconds per wall second of a rig's physics with the time loop in the kernel
    (``node_overrides``: WireParams fields replaced in the wires of more than one node)."""
    return _run(list(wires), sim_s, repeats, node_overrides=node_overrides)


def batch_wire_seconds_per_s(
    n_wires: int = 1000, sim_s: float = 50.0, repeats: int = 3, wire: str = "lumped"
) -> float:
    """Wire-seconds per wall second of ``n_wires`` wires of preset ``wire`` at 50 ms steps."""
    return n_wires * _run([wire] * n_wires, sim_s, repeats)


def batch_wire_seconds_per_s_threads(
    n_wires: int = 1000, sim_s: float = 50.0, repeats: int = 3, wire: str = "lumped",
    block: int = 64,
) -> float:
    """:func:`batch_wire_seconds_per_s` with the wires on all of numba's threads (the
    machine's cores, ``NUMBA_NUM_THREADS``) in blocks of ``block``."""
    return n_wires * _run([wire] * n_wires, sim_s, repeats, block)


def compile_time_s() -> dict[str, float]:
    """Seconds to import the kernel and step a rig once in a fresh process, without and with cache.

    Runs ``python -c`` twice with numba's cache in a fresh temporary directory
    (``NUMBA_CACHE_DIR``): the first run compiles, the second loads the cache.
    """
    code = (
        "import time; t0 = time.perf_counter(); "
        "from smarig.plant import Rig; r = Rig.from_presets(['sma1', 'sma2']); "
        "r.step(0.05, [1, 0]); print(time.perf_counter() - t0)"
    )
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        for key in ("compile_s", "cached_s"):
            res = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            )
            out[key] = float(res.stdout.strip().splitlines()[-1])
    return out
