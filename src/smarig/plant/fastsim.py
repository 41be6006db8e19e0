"""Noise-free runs of the thesis's experiments with the time loop in the kernel (for calibration).

The same plant as :class:`smarig.plant.Rig` and :mod:`smarig.plant.experiments`
(the measurement pulse folded into the duty, 20 Hz, a settled start), without
the sensors: the displacement is the model's, not the laser's counts, so a
run costs milliseconds. :mod:`smarig.plant.calibrate` fits on these;
its table re-measures the fitted presets through the sampled, noisy path.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from smarig.plant.params import RigParams, WireParams
from smarig.types import SUPPLY_V

DEFAULT_PULSE_S = 1.1e-3


@dataclass(frozen=True)
class Run:
    """A noise-free run: per-sample arrays (n,) or (n, wires)."""

    t_s: np.ndarray
    disp_mm: np.ndarray
    r_ohm: np.ndarray
    temperature_c: np.ndarray
    xi: np.ndarray
    t_max_c: np.ndarray


State = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def settled(
    wires: Sequence[WireParams],
    rig: RigParams,
    sample_s: float = 0.05,
    pulse_s: float = DEFAULT_PULSE_S,
    settle_s: float = 90.0,
) -> State:
    """Kernel arrays (P, S, E, OUT) of ``wires`` idled ``settle_s`` with the measurement pulse."""
    from smarig.plant import kernel

    P, S, E, OUT = kernel.build(list(wires), rig)
    w = len(wires)
    if settle_s > 0.0 and pulse_s > 0.0:
        n0 = int(round(settle_s / sample_s))
        rec0 = np.empty((0, w, kernel.NO))
        kernel.run_wires(P, S, E, OUT, sample_s, np.full((n0, w), pulse_s / sample_s), 0, rec0)
    return P, S, E, OUT


def compliances(wires: Sequence[WireParams]) -> tuple[np.ndarray, np.ndarray]:
    """Each wire's martensite compliance L/(A E_M) and its change to austenite (m/N): the
    Reuss mix is c0 + cd xi."""
    c0 = np.array([x.length_m / (x.area_m2 * x.youngs_m_pa) for x in wires])
    cd = np.array(
        [x.length_m / x.area_m2 * (1.0 / x.youngs_a_pa - 1.0 / x.youngs_m_pa) for x in wires]
    )
    return c0, cd


def series_displacement_mm(rig: RigParams, u_sum: Any, cdxi_sum: Any, c_sum: Any) -> Any:
    """Displacement (mm) of wires in series with the rig's spring: the sum of their free
    contractions ``u_sum`` (m), of cd xi and of their compliances (docs/simulator.md,
    Mechanics)."""
    k, f0 = rig.spring_n_per_m, rig.pretension_n
    return (u_sum - f0 * cdxi_sum) / (1.0 + k * c_sum) * 1e3


def run(
    wires: Sequence[WireParams],
    rig: RigParams,
    duties: np.ndarray,
    sample_s: float = 0.05,
    pulse_s: float = DEFAULT_PULSE_S,
    settle_s: float = 90.0,
    start: State | None = None,
) -> Run:
    """Step ``wires`` through ``duties`` (n, wires) commanded on-fractions, one row per sample.

    Sample i is the state before row i is applied (as the firmware reads, then heats).
    ``start``: arrays from :func:`settled` to start from (copied; else settled here).
    """
    from smarig.plant import kernel

    if start is None:
        start = settled(wires, rig, sample_s, pulse_s, settle_s)
    P, S, E, OUT = (a.copy() for a in start)
    w = len(wires)
    frac = pulse_s / sample_s
    d = np.clip(np.asarray(duties, dtype=float), 0.0, 1.0)
    d_eff = d * (1.0 - frac) + frac if pulse_s > 0.0 else d
    n = d.shape[0]
    rec = np.empty((n, w, kernel.NO))
    rec[0] = OUT
    kernel.run_wires(P, S, E, OUT, sample_s, np.ascontiguousarray(d_eff[: n - 1]), 1, rec[1:])
    xi = rec[:, :, kernel.O_XI]
    u = rec[:, :, kernel.O_U]
    c0, cd = compliances(wires)
    disp = series_displacement_mm(rig, u.sum(1), (cd * xi).sum(1), (c0 + cd * xi).sum(1))
    return Run(
        np.arange(n) * sample_s,
        disp,
        rec[:, :, kernel.O_R],
        rec[:, :, kernel.O_T],
        xi,
        rec[:, :, kernel.O_TMAX],
    )


def binary(
    wires: Sequence[WireParams],
    rig: RigParams,
    index: int,
    heat_s: float,
    volts: float = SUPPLY_V,
    pre_s: float = 5.0,
    post_s: float = 110.0,
    pulse_s: float = DEFAULT_PULSE_S,
    settle_s: float = 90.0,
    start: State | None = None,
) -> Run:
    """The binary cycle of :func:`smarig.plant.experiments.binary_cycle`, noise-free."""
    dt = 0.05
    n = int(round((pre_s + heat_s + post_s) / dt)) + 1
    t = np.arange(n) * dt
    d = np.zeros((n, len(wires)))
    d[(t >= pre_s - 1e-9) & (t < pre_s + heat_s - 1e-9), index] = volts / rig.supply_v
    return run(wires, rig, d, dt, pulse_s, settle_s, start)
