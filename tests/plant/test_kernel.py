"""The compiled kernel: one implementation, checked against its oracles.

- ``lumped`` (one node, no ends) against the plain-float lumped step it replaced
  (:mod:`smarig.plant.lumped_ref`);
- every preset against the same kernel source run as plain Python;
- the time loops (batch, replay) against stepping the rig;
- the fallback without numba (``SMARIG_NO_NUMBA=1``).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from _shared import ROOT
from smarig.plant import PRESETS, RIG_PRESETS, Rig, kernel, preset
from smarig.plant.lumped_ref import WireSim


def _schedule(seed: int, n: int, n_wires: int) -> list[tuple[float, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        d = rng.uniform(0, 1, n_wires) if (k // 150) % 2 == 0 else rng.uniform(0, 0.2, n_wires)
        if k % 7 == 0:  # the firmware's split: 1.1 ms pulse at full power, then the rest
            out.append((0.0011, np.ones(n_wires)))
            out.append((0.0489, d))
        else:
            out.append((0.05 if k % 11 else 0.31, d))
    return out


def test_lumped_kernel_reproduces_the_plain_float_lumped_step():
    wires = [preset("lumped"), preset("lumped", ambient_c=30.0), preset("ch6")]
    params = RIG_PRESETS["sma1"]
    rig = Rig(wires, params, noise=False)
    sims = [WireSim(w, params) for w in wires]
    worst_t = worst_x = worst_r = 0.0
    for dt, d in _schedule(0, 3000, len(wires)):
        rig.step(dt, list(d))
        for s, dd in zip(sims, d, strict=True):
            s.advance(dt, float(dd))
        tr = rig.truth()
        worst_t = max(
            worst_t, max(abs(s.t_c - t) for s, t in zip(sims, tr.temperature_c, strict=True))
        )
        worst_x = max(worst_x, max(abs(s.xi - x) for s, x in zip(sims, tr.xi, strict=True)))
        worst_r = max(worst_r, max(abs(s.r_ohm - r) for s, r in zip(sims, tr.r_ohm, strict=True)))
    assert worst_t < 1e-9 and worst_x < 1e-9 and worst_r < 1e-12


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_compiled_and_pure_python_kernels_agree(name):
    ref = kernel.reference()
    assert not ref.COMPILED
    wires = [preset(name), preset(name, ambient_c=28.0)]
    params = RIG_PRESETS[name]
    a = kernel.build(wires, params)
    b = ref.build(wires, params)
    worst = 0.0
    for dt, d in _schedule(1, 1500, len(wires)):
        kernel.step_wires(*a, dt, d)
        ref.step_wires(*b, dt, d)
        for x, y in ((a[1], b[1]), (a[2], b[2]), (a[3], b[3])):
            worst = max(worst, float(np.max(np.abs(x - y) / (np.abs(y) + 1e-12))))
    assert worst < 1e-9


def test_lumped_branch_of_step_wires_is_the_general_node_loop_to_the_last_bit():
    # step_wires runs one-node wires without end nodes through its own copy of the
    # loop; advance_wire (the node loop) must give the same bits for them.
    wires = [preset("lumped"), preset("sma2", ambient_c=30.0), preset("ch6")]
    params = RIG_PRESETS["sma1"]
    a = kernel.build(wires, params)
    b = kernel.build(wires, params)
    for dt, d in _schedule(2, 1500, len(wires)):
        kernel.step_wires(*a, dt, d)
        for w in range(len(wires)):
            kernel.advance_wire(*b, w, dt, float(min(max(d[w], 0.0), 1.0)))
        for x, y in zip(a[1:], b[1:], strict=True):  # state, ends, outputs
            assert np.array_equal(x, y)


def test_time_loop_in_the_kernel_equals_stepping_the_rig():
    names = ["sma1", "sma2"]
    wires = [preset(n) for n in names]
    params = RIG_PRESETS["sma1"]
    rng = np.random.default_rng(3)
    duties = np.where(rng.uniform(size=(400, 2)) < 0.3, 1.0, 0.022)
    rig = Rig(wires, params, noise=False)
    temps = []
    for row in duties:
        rig.step(0.05, list(row))
        temps.append(rig.truth().temperature_c)
    P, S, E, OUT = kernel.build(wires, params)
    rec = np.empty((400, 2, kernel.NO))
    kernel.run_wires(P, S, E, OUT, 0.05, duties, 1, rec)
    assert np.allclose(rec[:, :, kernel.O_T], np.array(temps), rtol=0, atol=1e-12)


def test_runs_without_numba_with_a_warning():
    code = (
        "import warnings, sys\n"
        "warnings.simplefilter('always')\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    from smarig.plant import Rig\n"
        "    rig = Rig.from_presets(['sma1', 'sma2'], noise=False)\n"
        "    rig.step(1.0, [1.0, 0.0])\n"
        "from smarig.plant import kernel\n"
        "print(kernel.COMPILED, 'numba' in sys.modules, any('numba' in str(x.message).lower() for x in w))\n"
        "print(repr(rig.truth().temperature_c[0]))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "SMARIG_NO_NUMBA": "1"}
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0] == "False False True"
    rig = Rig.from_presets(["sma1", "sma2"], noise=False)
    rig.step(1.0, [1.0, 0.0])
    assert float(lines[1]) == pytest.approx(rig.truth().temperature_c[0], rel=1e-9)


def test_threaded_batch_is_the_serial_batch_to_the_last_bit():
    import numpy as np

    from smarig.plant import kernel
    from smarig.plant.bench import _schedule
    from smarig.plant.params import RIG_PRESETS, preset

    names = ["lumped", "sma1_nodes", "lumped", "ch6", "sma2_nodes", "lumped", "lumped"]
    wires = [preset(n) for n in names]
    d = _schedule(600, len(names), 0.05)
    a = kernel.build(wires, RIG_PRESETS["sma1"])
    b = kernel.build(wires, RIG_PRESETS["sma1"])
    ra = np.empty((60, len(names), kernel.NO))
    rb = np.empty_like(ra)
    kernel.run_wires(*a, 0.05, d, 10, ra)
    kernel.run_wires_threads(*b, 0.05, d, 10, rb, 3)  # blocks of 3, 3 and 1 wires
    assert np.array_equal(ra, rb)
    assert all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b, strict=True))


def test_compiled_and_pure_python_kernels_agree_on_a_graded_wire():
    from dataclasses import replace

    ref = kernel.reference()
    wires = [
        replace(preset("sma1_nodes"), n_nodes=12, node_grading=1.5),
        replace(preset("sma2_nodes"), n_nodes=11, node_grading=1.8, ambient_c=28.0),
    ]
    params = RIG_PRESETS["sma1"]
    a = kernel.build(wires, params)
    b = ref.build(wires, params)
    assert a[0][0, kernel.P_GRADED] == 1.0
    worst = 0.0
    for dt, d in _schedule(5, 1500, len(wires)):
        kernel.step_wires(*a, dt, d)
        ref.step_wires(*b, dt, d)
        for x, y in ((a[1], b[1]), (a[2], b[2]), (a[3], b[3])):
            worst = max(worst, float(np.max(np.abs(x - y) / (np.abs(y) + 1e-12))))
    assert worst < 1e-9
