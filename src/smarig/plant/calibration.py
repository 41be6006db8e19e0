"""Calibration of the presets against the thesis's measurements (chapters 3 and 4).

Every simulated figure here is computed the way the thesis measured it: a
binary 5 V pulse on a settled two-wire rig sampled at 20 Hz with the
measurement pulse, the displacement read through the laser's ADC counts
(noise and quantisation included), and the criteria of
:func:`smarig.analysis.cycle.cycle_figures`; resistances from the tap counts
by eq. 3-1, filtered by the thesis's 3rd-order 2 Hz Butterworth (zero-phase
here, since this is offline), read at the cycle's points.

:func:`calibration_rows` gives thesis value, simulated value and error for
each row of the calibration table (SMA1's latency and stroke against heating
time, both wires' cycle times, corner resistances); :func:`calibration_markdown`
renders that table in docs/simulator.md. :func:`solve_resistance_lines` is the step that fits a
preset's R(T, xi) lines through the four corner resistances.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np
from scipy.signal import butter, sosfiltfilt

from smarig.analysis.cycle import CycleFigures, cycle_figures
from smarig.plant.experiments import DEFAULT_PULSE_S, Trace, binary_cycle
from smarig.plant.params import RIG_PRESETS, WireParams, preset
from smarig.plant.rig import Rig

log = logging.getLogger(__name__)

#: Digest section 3: SMA1 at 24 °C, 5 V pulses; heating time (s) -> (T_cd s, max displacement mm).
THESIS_LATENCY_SMA1: dict[float, tuple[float, float]] = {
    10.0: (20.0, 0.90),
    9.0: (18.6, 0.90),
    8.0: (18.5, 0.90),
    7.0: (17.0, 0.90),
    6.0: (16.0, 0.90),
    5.0: (13.0, 0.84),
    4.0: (7.6, 0.75),
}

#: Digest section 3: cycle breakdown at the chosen heating times.
THESIS_CYCLE: dict[str, dict[str, float]] = {
    "sma1": {
        "heat_s": 5.0,
        "T_ab_s": 1.8,
        "T_bc_s": 3.2,
        "T_cd_s": 13.0,
        "T_df_s": 36.0,
        "cycle_s": 54.0,
        "max_disp_mm": 0.84,
    },
    "sma2": {
        "heat_s": 3.0,
        "T_ab_s": 1.7,
        "T_bc_s": 1.3,
        "T_cd_s": 14.0,
        "T_df_s": 37.0,
        "cycle_s": 55.0,
        "max_disp_mm": 0.71,
    },
}

#: Digest section 4: corner resistances (ohm) and the loop's displacement extremes (mm).
THESIS_CORNERS: dict[str, dict[str, float]] = {
    "sma1": {
        "R_mf": 1.515,
        "R_as": 1.535,
        "R_af": 1.480,
        "R_ms": 1.470,
        "max_mm": 0.84,
        "min_mm": -0.08,
    },
    "sma2": {
        "R_mf": 1.413,
        "R_as": 1.445,
        "R_af": 1.390,
        "R_ms": 1.360,
        "max_mm": 0.71,
        "min_mm": -0.02,
    },
}

WIRES = ("sma1", "sma2")


@dataclass(frozen=True)
class CycleRun:
    """One simulated binary cycle and its analysis."""

    wire: str
    index: int
    heat_s: float
    trace: Trace
    figures: CycleFigures
    heat_on_s: float


@dataclass(frozen=True)
class Row:
    """One line of the calibration table."""

    item: str
    quantity: str
    thesis: float
    simulated: float
    tolerance: str
    ok: bool

    @property
    def error(self) -> float:
        return self.simulated - self.thesis


def run_binary(
    wire: str,
    heat_s: float,
    seed: int = 1,
    noise: bool = True,
    pulse_s: float = DEFAULT_PULSE_S,
    wires: dict[str, WireParams] | None = None,
    post_s: float = 110.0,
) -> CycleRun:
    """A 5 V binary cycle of ``wire`` ("sma1" or "sma2") on the two-wire rig, analysed."""
    ws = {n: (wires or {}).get(n, preset(n)) for n in WIRES}
    rig = Rig([ws[n] for n in WIRES], RIG_PRESETS["sma1"], seed=seed, noise=noise)
    k = WIRES.index(wire)
    pre = 5.0
    tr = binary_cycle(rig, k, heat_s, pre_s=pre, post_s=post_s, pulse_s=pulse_s)
    fig = cycle_figures(tr.t_s, tr.disp_mm, pre, pre + heat_s)
    return CycleRun(wire, k, heat_s, tr, fig, pre)


def filtered_resistance(trace: Trace, k: int, cutoff_hz: float = 2.0) -> np.ndarray:
    """Eq. 3-1 resistance of wire ``k`` from the tap counts, 3rd-order Butterworth, zero-phase."""
    fs = 1.0 / float(np.median(np.diff(trace.t_s)))
    sos = butter(3, cutoff_hz, fs=fs, output="sos")
    return sosfiltfilt(sos, trace.r_meas_ohm[:, k])


def corner_times(run: CycleRun) -> dict[str, float]:
    """Times (s) of the four corners: heating on (R_mf), b (R_as), heating off (R_af), d (R_ms)."""
    f = run.figures
    return {"R_mf": f.heat_on_s, "R_as": f.b_s, "R_af": f.heat_off_s, "R_ms": f.ms_s}


def corner_resistances(run: CycleRun) -> dict[str, float]:
    """The four corner resistances (ohm) measured on the simulated trace.

    R_mf is the mean of the last second before heating on; the others are the
    filtered eq. 3-1 resistance at b, at heating off and at d.
    """
    r = filtered_resistance(run.trace, run.index)
    t = run.trace.t_s
    times = corner_times(run)
    pre = (t < times["R_mf"]) & (t >= times["R_mf"] - 1.0)
    out = {"R_mf": float(np.mean(r[pre]))}
    for key in ("R_as", "R_af", "R_ms"):
        out[key] = float(np.interp(times[key], t, r))
    return out


def solve_resistance_lines(
    wire: WireParams, run: CycleRun, targets: dict[str, float]
) -> WireParams:
    """R(T, xi) lines through the four target corners at the simulated corner states.

    Reads the model's temperature and fraction at the corner times of ``run``
    and solves the 4 x 4 linear system for r_m, slope_m, r_a, slope_a.
    """
    t = run.trace.t_s
    rows, rhs = [], []
    for key, tc in corner_times(run).items():
        if key == "R_mf":
            sel = (t < tc) & (t >= tc - 1.0)
            temp = float(np.mean(run.trace.temperature_c[sel, run.index]))
            xi = float(np.mean(run.trace.xi[sel, run.index]))
        else:
            temp = float(np.interp(tc, t, run.trace.temperature_c[:, run.index]))
            xi = float(np.interp(tc, t, run.trace.xi[:, run.index]))
        d = temp - wire.r_ref_c
        rows.append([1.0 - xi, (1.0 - xi) * d, xi, xi * d])
        rhs.append(targets[key])
    r_m, s_m, r_a, s_a = np.linalg.solve(np.array(rows), np.array(rhs))
    return replace(
        wire,
        r_m_ohm=float(r_m),
        r_m_slope_ohm_k=float(s_m),
        r_a_ohm=float(r_a),
        r_a_slope_ohm_k=float(s_a),
    )


def calibrate_resistance(wire_name: str, iterations: int = 4) -> WireParams:
    """Re-solve a preset's resistance lines until the noise-free loop passes through the corners."""
    wires = {n: preset(n) for n in WIRES}
    heat = THESIS_CYCLE[wire_name]["heat_s"]
    for _ in range(iterations):
        run = run_binary(wire_name, heat, noise=False, wires=wires)
        wires[wire_name] = solve_resistance_lines(wires[wire_name], run, THESIS_CORNERS[wire_name])
    return wires[wire_name]


def _row(item: str, quantity: str, thesis: float, sim: float, tol: str, ok: bool) -> Row:
    return Row(item, quantity, thesis, sim, tol, bool(ok))


def calibration_rows(seed: int = 1) -> list[Row]:
    """Thesis value against simulated value, per row of the table of docs/simulator.md."""
    rows: list[Row] = []
    for heat, (t_cd, d_max) in sorted(THESIS_LATENCY_SMA1.items()):
        f = run_binary("sma1", heat, seed=seed).figures
        rows.append(
            _row(
                f"1. SMA1 {heat:g} s",
                "T_cd (s)",
                t_cd,
                f.T_cd_s,
                "25 %",
                abs(f.T_cd_s - t_cd) <= 0.25 * t_cd,
            )
        )
        rows.append(
            _row(
                f"1. SMA1 {heat:g} s",
                "max displacement (mm)",
                d_max,
                f.max_disp_mm,
                "0.05 mm",
                abs(f.max_disp_mm - d_max) <= 0.05,
            )
        )
    for wire, row in THESIS_CYCLE.items():
        run = run_binary(wire, row["heat_s"], seed=seed)
        f = run.figures
        label = f"2. {wire.upper()} {row['heat_s']:g} s"
        for key in ("T_ab_s", "T_bc_s", "T_cd_s", "T_df_s"):
            sim = getattr(f, key)
            rows.append(
                _row(
                    label,
                    key[:-2] + " (s)",
                    row[key],
                    sim,
                    "25 %",
                    abs(sim - row[key]) <= 0.25 * row[key],
                )
            )
        rows.append(
            _row(
                label,
                "cycle (s)",
                row["cycle_s"],
                f.cycle_s,
                "10 %",
                abs(f.cycle_s - row["cycle_s"]) <= 0.10 * row["cycle_s"],
            )
        )
        rows.append(
            _row(
                label,
                "max displacement (mm)",
                row["max_disp_mm"],
                f.max_disp_mm,
                "0.05 mm",
                abs(f.max_disp_mm - row["max_disp_mm"]) <= 0.05,
            )
        )
        corners = corner_resistances(run)
        target = THESIS_CORNERS[wire]
        for key in ("R_mf", "R_as", "R_af", "R_ms"):
            rows.append(
                _row(
                    f"3. {wire.upper()} corners",
                    f"{key} (ohm)",
                    target[key],
                    corners[key],
                    "5 mohm",
                    abs(corners[key] - target[key]) <= 0.005,
                )
            )
        t = run.trace.t_s
        dip = float(
            np.min(run.trace.disp_mm[(t >= f.heat_on_s) & (t <= f.b_s + 0.5)])
            - np.median(run.trace.disp_mm[t < f.heat_on_s])
        )
        rows.append(
            _row(
                f"3. {wire.upper()} corners",
                "displacement min (mm)",
                target["min_mm"],
                dip,
                "(not required)",
                abs(dip - target["min_mm"]) <= 0.03,
            )
        )
    return rows


def calibration_markdown(rows: list[Row] | None = None) -> str:
    """The calibration table as Markdown."""
    rows = calibration_rows() if rows is None else rows
    lines = [
        "| item | quantity | thesis | simulated | error | tolerance | within |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        digits = 3 if ("ohm" in r.quantity or "mm" in r.quantity) else 2
        err = (
            f"{r.error * 1000:+.1f} mohm"
            if "ohm" in r.quantity
            else f"{r.error:+.{digits}f}"
            + ("" if "mm" in r.quantity else f" ({100 * r.error / r.thesis:+.0f} %)")
        )
        lines.append(
            f"| {r.item} | {r.quantity} | {r.thesis:.{digits}f} | {r.simulated:.{digits}f} | "
            f"{err} | {r.tolerance} | {'yes' if r.ok else 'NO'} |"
        )
    return "\n".join(lines) + "\n"
