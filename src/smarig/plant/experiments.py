"""The thesis's experiments, run on a :class:`~smarig.plant.Rig` and sampled like the firmware does.

Each sample tick (period ``sample_s``, 20 Hz by default) reads, for every
wire, its three taps (mean of three 10-bit conversions) during a measurement
pulse if enabled, then the laser and the load cell, then the plant steps one
period with the commanded duty plus the pulse's extra on-time folded in:
duty_eff = (d (P - p) + p) / P for pulse length p and period P (the default
p = 1.1 ms is the firmware's ``pulse_us``). Counts are converted back to mm,
N and ohm with the RigParams constants, as the host does.

Nothing here reads a clock or a file: these are pure functions of the rig.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from smarig.errors import PlantError
from smarig.plant.rig import Rig
from smarig.plant.sensors import tap_counts
from smarig.types import SUPPLY_V

DEFAULT_PULSE_S = 1.1e-3


@dataclass(frozen=True)
class Trace:
    """A sampled run. Arrays have one row per sample; per-wire arrays are (n_samples, n_wires).

    Attributes
    ----------
    t_s : (n,) s
    duty : (n, w) commanded duty in [0, 1] after the sample
    taps_counts : (n, w, 3) v1, v2, v3 counts
    r_meas_ohm : (n, w) ohm, eq. 3-1 from the counts (nan when read without the pulse)
    disp_counts, load_counts : (n,) counts
    disp_mm : (n,) mm, from the counts (zero at the laser's zero volts)
    force_n : (n,) N, from the counts
    temperature_c, xi, r_ohm : (n, w) model truth
    true_disp_mm : (n,) model truth
    """

    t_s: np.ndarray
    duty: np.ndarray
    taps_counts: np.ndarray
    r_meas_ohm: np.ndarray
    disp_counts: np.ndarray
    load_counts: np.ndarray
    disp_mm: np.ndarray
    force_n: np.ndarray
    temperature_c: np.ndarray
    xi: np.ndarray
    r_ohm: np.ndarray
    true_disp_mm: np.ndarray


def run_schedule(
    rig: Rig,
    duties: Callable[[float], Sequence[float]],
    duration_s: float,
    sample_s: float = 0.05,
    pulse_s: float = DEFAULT_PULSE_S,
) -> Trace:
    """Run ``rig`` for ``duration_s`` with ``duties(t)`` (one value per wire in [0, 1]) per sample.

    ``t`` (and ``Trace.t_s``) is the time since the start of this recording, s.
    ``pulse_s`` = 0 disables the measurement pulse (taps then read with the MOSFET off).
    """
    if not (0.0 <= pulse_s < sample_s):
        raise PlantError(
            f"run_schedule: pulse_s: expected 0 <= pulse_s < {sample_s}, got {pulse_s}"
        )
    p = rig.params
    n = int(round(duration_s / sample_s)) + 1
    w = rig.n_wires
    t = np.empty(n)
    duty = np.empty((n, w))
    taps = np.empty((n, w, 3), dtype=np.int64)
    disp_c = np.empty(n, dtype=np.int64)
    load_c = np.empty(n, dtype=np.int64)
    temp = np.empty((n, w))
    xi = np.empty((n, w))
    r = np.empty((n, w))
    true_d = np.empty(n)
    pulse = pulse_s > 0.0
    frac = pulse_s / sample_s
    t_start = rig.t_s
    for i in range(n):
        t[i] = rig.t_s - t_start
        for k in range(w):
            taps[i, k] = tap_counts(rig, k, pulse)
        disp_c[i] = rig.adc(rig.displacement_volts())
        load_c[i] = rig.adc(rig.load_volts())
        tr = rig.truth()
        temp[i] = tr.temperature_c
        xi[i] = tr.xi
        r[i] = tr.r_ohm
        true_d[i] = tr.displacement_mm
        d = [min(max(float(x), 0.0), 1.0) for x in duties(t[i])]
        duty[i] = d
        if i < n - 1:
            rig.step(sample_s, [x * (1.0 - frac) + frac for x in d] if pulse else d)
    scale = p.adc_vref_v / p.adc_max_count
    disp_mm = (disp_c * scale - p.laser_zero_v) * p.laser_mm_per_v
    force = (load_c * scale - p.load_zero_v) * p.load_n_per_v
    v1, v2, v3 = (taps[..., j].astype(float) for j in range(3))
    with np.errstate(divide="ignore", invalid="ignore"):
        r_meas = np.where(v2 - v3 > 0, p.r_shunt_ohm * (v1 - v2) / (v2 - v3), np.nan)
    if not pulse:
        r_meas[:] = np.nan  # taps read with the MOSFET off: no current, no resistance
    return Trace(t, duty, taps, r_meas, disp_c, load_c, disp_mm, force, temp, xi, r, true_d)


def settle(
    rig: Rig, duration_s: float, sample_s: float = 0.05, pulse_s: float = DEFAULT_PULSE_S
) -> None:
    """Idle ``rig`` for ``duration_s`` with duty 0 and the measurement pulse (no record)."""
    if duration_s <= 0.0:
        return
    frac = pulse_s / sample_s
    rig.step_repeat(sample_s, [frac] * rig.n_wires, int(round(duration_s / sample_s)))


def binary_cycle(
    rig: Rig,
    wire: int,
    heat_s: float,
    volts: float = SUPPLY_V,
    pre_s: float = 5.0,
    post_s: float = 100.0,
    sample_s: float = 0.05,
    pulse_s: float = DEFAULT_PULSE_S,
    settle_s: float = 90.0,
) -> Trace:
    """Binary control (chapter 3): wire ``wire`` at ``volts`` (PWM average of 5 V) for ``heat_s``.

    The rig first idles ``settle_s`` unrecorded (duty 0, pulses on), so that every
    wire starts from the steady state the measurement pulse keeps it in, as a
    bench that has been streaming for a while does. Heating starts ``pre_s`` into
    the trace and the trace continues ``post_s`` after heating off. Other wires
    get duty 0.
    """
    if not 0 <= wire < rig.n_wires:
        raise PlantError(f"binary_cycle: wire: expected 0..{rig.n_wires - 1}, got {wire}")
    settle(rig, settle_s, sample_s, pulse_s)
    d_on = volts / rig.params.supply_v
    on, off = pre_s, pre_s + heat_s
    eps = 1e-9

    def schedule(t: float) -> list[float]:
        d = [0.0] * rig.n_wires
        if on - eps <= t < off - eps:
            d[wire] = d_on
        return d

    return run_schedule(rig, schedule, pre_s + heat_s + post_s, sample_s, pulse_s)


def triangle_volts(peaks_v: Sequence[float], slope_v_s: float, t_s: float) -> float:
    """Triangular heating voltage (chapter 6): rises from 0 to each peak and back at ``slope_v_s``."""
    t = t_s
    for peak in peaks_v:
        half = peak / slope_v_s
        if t < 2.0 * half:
            return slope_v_s * t if t < half else peak - slope_v_s * (t - half)
        t -= 2.0 * half
    return 0.0


def triangle_duration_s(peaks_v: Sequence[float], slope_v_s: float) -> float:
    """Total length of :func:`triangle_volts`, s."""
    return float(sum(2.0 * p / slope_v_s for p in peaks_v))
