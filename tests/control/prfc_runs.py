"""PRFC on the in-process rig with ground truth (tests and the tuning runs of docs/prfc.md).

The controller is built from configs/prfc.yaml (with overrides) exactly as
``smarig run prfc`` builds it; the harness adds the plant's true temperature
and contraction per wire, which a run directory does not have.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
from harness import Trace, run_closed_loop
from sim_runs import CONFIGS

from smarig.recipe import load_recipe
from smarig.runner.modes import build_controller


def controller(overrides=()):
    return build_controller(load_recipe(CONFIGS / "prfc.yaml", overrides=list(overrides)))


def phase_json(phase) -> str:
    doc = {n: {"r_mf_ohm": p.r_mf_ohm, "r_as_ohm": p.r_as_ohm, "r_af_ohm": p.r_af_ohm,
               "r_ms_ohm": p.r_ms_ohm, "stroke_mm": p.stroke_mm} for n, p in phase.items()}
    return "controller.phase_resistances=" + json.dumps(doc)


@dataclass(frozen=True)
class HoldStats:
    """One hold of one wire, from when its reference reached its final value (R_ms, or
    just above the minimum when that lies above R_ms), over ``window_s``; errors
    against R_ms."""

    wire: int
    t0_s: float
    rms_mohm: float
    mean_mohm: float
    contraction_drift_mm: float
    disp_drift_mm: float
    t_max_c: float


def hold_stats(tr: Trace, phase, window_s: float = 60.0) -> list[HoldStats]:
    a = tr.arrays()
    t = a["t"]
    out = []
    for k, p in enumerate(phase):
        st = np.array([s[k] for s in tr.states])
        held = st == "holding"
        starts = np.nonzero(held & ~np.r_[False, held[:-1]])[0]
        ends = np.nonzero(held & ~np.r_[held[1:], False])[0]
        at_ref = np.zeros(len(t), dtype=bool)
        for i0, i1 in zip(starts, ends, strict=True):  # the hold's final reference reached
            at_ref[i0:i1 + 1] = np.isclose(a["r_ref"][i0:i1 + 1, k], a["r_ref"][i1, k])
        for i0 in np.nonzero(at_ref & ~np.r_[False, at_ref[:-1]])[0]:
            t0 = t[i0]
            m = (t >= t0) & (t <= t0 + window_s) & (st == "holding")
            if t[m][-1] - t0 < window_s - 0.1:
                continue
            e = a["r"][m, k] - p.r_ms_ohm
            c = a["contraction"][m, k]
            d = a["disp"][m]
            out.append(HoldStats(k, float(t0), float(1e3 * np.sqrt(np.mean(e**2))),
                                 float(1e3 * e.mean()), float(c.max() - c.min()),
                                 float(d.max() - d.min()), float(a["temp"][m, k].max())))
    return out


def long_holds(overrides=(), order="[sma1, sma2]", dwell_s=75.0, cycles=2) -> tuple[Trace, tuple]:
    """Each wire held dwell_s before the next heats (the 60 s hold test)."""
    c = controller([*overrides, f"controller.dwell_s={dwell_s}", f"controller.cycles={cycles}",
                    f"controller.order={order}"])
    tr = run_closed_loop(c, duration_s=cycles * 2 * (dwell_s + 80))
    return tr, c.s.phase


def held_levels(tr: Trace) -> dict[int, list[float]]:
    """Each wire's true contraction (mm) at each of its releases."""
    a = tr.arrays()
    out: dict[int, list[float]] = {}
    for e in tr.events:
        if e["kind"] == "release":
            i = int(np.searchsorted(a["t"], e["t_s"]))
            out.setdefault(e["wire"], []).append(float(a["contraction"][i, e["wire"]]))
    return out
