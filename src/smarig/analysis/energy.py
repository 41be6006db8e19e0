"""Electrical heating energy of a wire, from its voltage taps (the thesis does not report it).

During the measurement pulse the MOSFET is fully on, so the taps give the
on-state of the circuit: wire voltage v1 - v2, current (v2 - v3) / R_shunt.
The mean power over a sample period is the commanded duty (PWM / 255)
times that on-power:

    P = duty * (v1 - v2) * (v2 - v3) / R_shunt          (W)

and the energy is its sum over the sample periods, each command holding
until the next frame. Samples whose taps show no current (pulse off, or a
torn reading) take the on-power of the nearest sample with current. The
measurement pulses themselves are not counted (about 1.1 ms of full power per
50 ms sample, roughly 2 % of full power, during heating and cooling alike).
"""

from __future__ import annotations

import logging

import numpy as np

from smarig.errors import AnalysisError
from smarig.record import RunData
from smarig.types import PWM_MAX

log = logging.getLogger(__name__)

MIN_SHUNT_V = 0.05  # below this shunt voltage the taps show no current, V


def shunt_ohm(run: RunData, wire: str, default: float = 1.1) -> float:
    """The wire's shunt from run.yaml (``recipe.rig.wires[].r_shunt_ohm``), ohm."""
    for w in run.run_meta.wires:
        if w.get("name") == wire and "r_shunt_ohm" in w:
            return float(w["r_shunt_ohm"])
    log.info("%s: no r_shunt_ohm for %s in run.yaml: using %.3g ohm", run.path, wire, default)
    return default


def on_power_w(v1: np.ndarray, v2: np.ndarray, v3: np.ndarray, r_shunt_ohm: float) -> np.ndarray:
    """Wire power with the MOSFET on, W; nan where the taps show no current."""
    i = (v2 - v3) / r_shunt_ohm
    p = (v1 - v2) * i
    return np.where((v2 - v3) > MIN_SHUNT_V, p, np.nan)


def power_trace_w(run: RunData, wire: str) -> np.ndarray:
    """Mean heating power of ``wire`` over each sample period, W (see module docstring)."""
    p_on = on_power_w(
        run.wire(wire, "v1"), run.wire(wire, "v2"), run.wire(wire, "v3"), shunt_ohm(run, wire)
    )
    good = np.isfinite(p_on)
    if not np.any(good):
        raise AnalysisError(
            f"{run.path}: wire {wire}: no sample with current through the shunt "
            f"(v2 - v3 > {MIN_SHUNT_V} V): heating energy cannot be computed"
        )
    idx = np.arange(len(p_on))
    p_on = np.interp(idx, idx[good], p_on[good])
    col = f"{wire}_duty_cmd" if f"{wire}_duty_cmd" in run.columns else f"{wire}_duty"
    duty = np.nan_to_num(run.col(col), nan=0.0) / PWM_MAX
    return duty * p_on


def cycle_energy_j(run: RunData, wire: str, t0_s: float, t1_s: float) -> float:
    """Heating energy of ``wire`` between ``t0_s`` and ``t1_s`` (s), J.

    Each sample's command holds until the next sample; the last period of
    the run has no successor and is not counted.
    """
    t = run.t
    p = power_trace_w(run, wire)
    dt = np.diff(t)
    keep = (t[:-1] >= t0_s) & (t[:-1] < t1_s)
    return float(np.sum(p[:-1][keep] * dt[keep]))
