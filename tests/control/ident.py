"""Phase resistances from a simulated binary cycle (the thesis's section 4 rules).

A small stand-in for ``smarig identify`` so the tests measure against the
simulated wires as they are at test time, not against constants.
"""

from __future__ import annotations

import numpy as np
from harness import Trace, run_closed_loop

from smarig.control import BinaryController, BinaryPlan
from smarig.control.prfc import PhaseResistances

HEAT_START_S = 5.0


def binary_trace(k: int, heat_s: float, presets=("sma1", "sma2"), duration_s=120.0, **kw) -> Trace:
    plans = tuple(BinaryPlan(HEAT_START_S, heat_s) if j == k else None for j in range(len(presets)))
    return run_closed_loop(BinaryController(plans), presets=presets, duration_s=duration_s, **kw)


def identify(trace: Trace, k: int, heat_s: float) -> PhaseResistances:
    a = trace.arrays()
    t, r, d = a["t"], a["r"][:, k], a["disp"]
    on, off = HEAT_START_S, HEAT_START_S + heat_s
    base = d[(t > on - 1.5) & (t < on)].mean()
    d = d - base
    r_mf = r[(t > on - 1.0) & (t < on)].mean()
    heating = (t >= on) & (t <= off)
    r_as = r[heating].max()
    r_af = r[np.searchsorted(t, off) - 1]
    i_max = int(np.argmax(d))
    stroke = d[i_max]
    after = np.nonzero((t > off) & (np.arange(len(t)) > i_max) & (d < 0.9 * stroke))[0]
    r_ms = r[after[0]]
    return PhaseResistances(float(r_mf), float(r_as), float(r_af), float(r_ms), float(stroke))
