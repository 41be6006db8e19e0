"""What a fit needs from one recorded run: the heating input of one wire and what was measured.

A run directory (docs/architecture.md, "Run directory") gives, per frame, the
duty the firmware applied (``<w>_duty``, 0..255, the duty in effect at that
sample tick), the resistance from the taps (``<w>_r_raw_ohm``, unfiltered, so
no filter lag enters the residuals) and the displacement (``disp_mm``, zeroed
at the first frame). The wire temperature is never recorded.

Heating input of the interval between frames i and i+1: the duty echoed in
frame i+1 (the command sent after frame i reaches the device a few ms after
tick i), plus, when frame i has the ``PULSE`` flag, the measurement pulse's
full-power on-time (``pulse_us`` from the hello reply, 1100 µs by default):

    d_eff = d + (1 - d) pulse_s / dt

which is what the simulated rig does (:mod:`smarig.sim.firmware`).

Before the first frame the wire is not at ambient: the firmware has been
sampling, with its pulses, since power-up. The replay therefore idles the
plant ``settle_s`` seconds at the pulse-only duty first (the sim's
``settle_s``, 90 s by default, read from the port URL in run.yaml; 90 s for
any other run recorded with the pulse on; 0 with the pulse off).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from smarig.errors import AnalysisError
from smarig.plant.params import PRESETS, RIG_PRESETS, RigParams
from smarig.types import PWM_MAX, Flags

if TYPE_CHECKING:
    from smarig.record.meta import RunMeta

log = logging.getLogger(__name__)

DEFAULT_PULSE_US = 1100
DEFAULT_SETTLE_S = 90.0


class FitError(AnalysisError):
    """A run cannot be fitted as asked (message says what was expected, what came, where)."""


@dataclass(frozen=True)
class FitData:
    """One run, reduced to one wire's input and the measurements a fit compares against.

    Attributes
    ----------
    source : str
        Run directory (or a label for in-process data).
    wire : str
        Wire (column prefix) that was heated.
    t_s : (n,) ndarray, s
        Frame times, strictly increasing.
    duty_eff : (n - 1,) ndarray
        Mean MOSFET on-fraction of each interval [t_i, t_i+1], pulse included.
    duty_pwm : (n,) ndarray
        Recorded duty (0..255) per frame, for plots.
    disp_mm : (n,) ndarray, mm
        Measured displacement (contraction positive, zeroed at the first frame).
    r_ohm : (n,) ndarray, ohm
        Measured (unfiltered) resistance; nan where none was measured.
    ambient_c : float, °C
        Ambient temperature of the run.
    rig : RigParams
        Circuit, spring and sensor constants the run was recorded with.
    sigma_disp_mm, sigma_r_ohm : float
        Noise level of each measurement (robust estimate, floored at the ADC step / sqrt 12).
    settle_s : float, s
        Idle time with measurement pulses before the first frame (replayed first).
    settle_duty : float
        Mean on-fraction during that idle time (the pulse's share of a sample period).
    """

    source: str
    wire: str
    t_s: np.ndarray
    duty_eff: np.ndarray
    duty_pwm: np.ndarray
    disp_mm: np.ndarray
    r_ohm: np.ndarray
    ambient_c: float
    rig: RigParams
    sigma_disp_mm: float
    sigma_r_ohm: float
    settle_s: float = 0.0
    settle_duty: float = 0.0

    @property
    def n(self) -> int:
        return len(self.t_s)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def volts(self) -> np.ndarray:
        """Thesis heating voltage 5 duty / 255 per frame, V (eq. 4-7)."""
        return self.rig.supply_v * self.duty_pwm / PWM_MAX

    @cached_property
    def replay_steps(self) -> tuple[np.ndarray, np.ndarray, int, float]:
        """What :func:`smarig.fit.replay.replay` steps through, worked out once per run:
        the frame intervals (s, C-contiguous), the duties (C-contiguous), and the settle's
        number of steps and their period (s).

        The intervals are in whole microseconds, as the device clock: a recorded 0.05 s
        interval that comes out as 0.0500000001 s from the float times would otherwise be
        split into two Euler substeps. The settle steps at the median interval."""
        dts = np.ascontiguousarray(np.round(np.diff(self.t_s) * 1e6) / 1e6)
        duties = np.ascontiguousarray(np.asarray(self.duty_eff, dtype=float))
        settle_steps, period = 0, 0.05
        if self.settle_s > 0.0:
            period = float(np.median(dts)) if len(dts) else 0.05
            settle_steps = int(round(self.settle_s / period))
        return dts, duties, settle_steps, period


def noise_level(y: np.ndarray, floor: float) -> float:
    """Robust white-noise standard deviation (MAD of first differences / sqrt 2), at least ``floor``."""
    y = y[np.isfinite(y)]
    if len(y) < 8:
        return floor
    d = np.diff(y)
    mad = float(np.median(np.abs(d - np.median(d))))
    sd = 1.4826 * mad / math.sqrt(2.0)
    # Quantised traces with little noise have a MAD of 0; fall back on the RMS of the differences
    # of the quietest tenth (a flat stretch), then the floor.
    if sd == 0.0:
        sd = float(np.sqrt(np.mean(np.sort(d**2)[: max(len(d) // 10, 1)])) / math.sqrt(2.0))
    return max(sd, floor)


def run_ambient_c(meta: RunMeta, wire: str, fallback_c: float) -> float:
    """Ambient of a run: recipe ``rig.ambient_c``, else the wire's recipe preset's, else ``fallback_c``."""
    rig = meta.rig
    if rig.get("ambient_c") is not None:
        return float(rig["ambient_c"])
    p = meta.wire(wire).get("preset")
    if isinstance(p, str) and p in PRESETS:
        return PRESETS[p].ambient_c
    return float(fallback_c)


def run_settle_s(meta: RunMeta) -> float | None:
    """Pre-run idle time: run.yaml ``settle_s``, else the sim URL's ``settle_s``, else None (default)."""
    if meta.settle_s is not None:
        return meta.settle_s
    port = meta.port or ""
    if port.startswith(("sim:", "avrsim:")) and "?" in port:
        from urllib.parse import parse_qs

        q = parse_qs(port.split("?", 1)[1])
        if q.get("settle_s"):
            try:
                return float(q["settle_s"][0])
            except ValueError:
                return None
    return None


def run_rig_params(meta: RunMeta, wire: str, base: RigParams) -> RigParams:
    """Rig constants of a run: the base with the recipe's shunt (and the preset's pretension)."""
    from dataclasses import replace

    w = meta.wire(wire)
    p = w.get("preset")
    rig = RIG_PRESETS[p] if isinstance(p, str) and p in RIG_PRESETS else base
    if w.get("r_shunt_ohm") is not None:
        rig = replace(rig, r_shunt_ohm=float(w["r_shunt_ohm"]))
    return rig


def from_arrays(
    t_s: np.ndarray,
    duty_pwm: np.ndarray,
    disp_mm: np.ndarray,
    r_ohm: np.ndarray,
    *,
    ambient_c: float,
    rig: RigParams,
    pulse: np.ndarray | bool = True,
    pulse_us: float = DEFAULT_PULSE_US,
    source: str = "arrays",
    wire: str = "wire",
    settle_s: float | None = None,
) -> FitData:
    """Build :class:`FitData` from per-frame arrays (duty in effect at each frame, 0..255).

    Raises
    ------
    FitError
        Arrays of different lengths, fewer than 20 frames, times not increasing,
        duties outside 0..255.
    """
    t = np.asarray(t_s, dtype=float)
    d = np.asarray(duty_pwm, dtype=float)
    y = np.asarray(disp_mm, dtype=float)
    r = np.asarray(r_ohm, dtype=float)
    where = f"{source}: wire {wire!r}"
    if not (t.shape == d.shape == y.shape == r.shape and t.ndim == 1):
        raise FitError(
            f"{where}: expected equal-length 1-D t, duty, disp, r; got "
            f"{t.shape}, {d.shape}, {y.shape}, {r.shape}"
        )
    pulse_arr = np.broadcast_to(np.asarray(pulse, dtype=bool), t.shape)
    keep = np.isfinite(t) & np.isfinite(d) & np.isfinite(y)
    t, d, y, r, pulse_arr = t[keep], d[keep], y[keep], r[keep], pulse_arr[keep]
    if len(t) < 20:
        raise FitError(
            f"{where}: expected at least 20 frames with time, duty and displacement, got {len(t)}"
        )
    if np.any(np.diff(t) <= 0):
        raise FitError(f"{where}: expected strictly increasing t_s")
    if d.min() < 0 or d.max() > PWM_MAX:
        raise FitError(f"{where}: expected duties 0..255, got {d.min():g}..{d.max():g}")
    dt = np.diff(t)
    on = d[1:] / PWM_MAX
    frac = np.where(pulse_arr[:-1], np.minimum(pulse_us * 1e-6 / dt, 1.0), 0.0)
    duty_eff = on + (1.0 - on) * frac
    q_disp = rig.adc_vref_v / rig.adc_max_count * rig.laser_mm_per_v
    sig_d = noise_level(y, q_disp / math.sqrt(12.0))
    sig_r = noise_level(r, 1e-4) if np.any(np.isfinite(r)) else 1e-3
    period = float(np.median(dt))
    pulsed = bool(pulse_arr[0])
    settle = (DEFAULT_SETTLE_S if settle_s is None else float(settle_s)) if pulsed else 0.0
    settle_duty = min(pulse_us * 1e-6 / period, 1.0) if pulsed else 0.0
    return FitData(
        source, wire, t, duty_eff, d, y, r, float(ambient_c), rig, sig_d, sig_r, settle, settle_duty
    )


def load_run(
    path: str | Path,
    wire: str | None = None,
    *,
    ambient_c: float | None = None,
    base_rig: RigParams | None = None,
) -> FitData:
    """Read a run directory for fitting ``wire`` (default: the only heated wire).

    Parameters
    ----------
    path : str or Path
        Run directory (frames.csv, run.yaml).
    wire : str, optional
        Wire name as in the recipe.
    ambient_c : float, °C, optional
        Overrides the ambient found in run.yaml.
    base_rig : RigParams, optional
        Rig constants when the recipe names no preset (default ``RigParams()``).

    Raises
    ------
    FitError
        No such wire, no heated wire, or more than one heated wire (the
        displacement is the sum of all wires: fit one wire per run).
    """
    from smarig.record import read_run

    run = read_run(path)
    where = f"{path}"
    if not run.wires:
        raise FitError(f"{where}: expected at least one wire in frames.csv, found none")
    heated = [w for w in run.wires if np.nanmax(run.wire(w, "duty"), initial=0.0) > 0]
    if wire is None:
        if len(heated) != 1:
            raise FitError(
                f"{where}: expected exactly one heated wire to fit (or --wire NAME), "
                f"got {heated or 'none'} among {run.wires}"
            )
        wire = heated[0]
    if wire not in run.wires:
        raise FitError(f"{where}: expected wire one of {run.wires}, got {wire!r}")
    others = [w for w in heated if w != wire]
    if others:
        raise FitError(
            f"{where}: wire(s) {others} were heated too; their stroke adds to the "
            f"displacement, so this run cannot identify {wire!r} alone"
        )
    meta = run.run_meta
    rig = run_rig_params(meta, wire, base_rig or RigParams())
    amb = ambient_c if ambient_c is not None else run_ambient_c(meta, wire, 24.0)
    pulse_us = float(meta.hello.get("pulse_us") or DEFAULT_PULSE_US)
    flags = run.columns.get("flags")
    if flags is not None and np.all(np.isfinite(flags)):
        pulse = (flags.astype(np.int64) & Flags.PULSE) != 0
    else:
        pulse = bool(meta.rig.get("pulse", True))
    r = run.wire(wire, "r_raw_ohm")
    settle = run_settle_s(meta)
    log.info(
        "%s: wire %s, %d frames, ambient %.1f °C, pulse_us %g",
        where,
        wire,
        len(run.t),
        amb,
        pulse_us,
    )
    return from_arrays(
        run.t,
        run.wire(wire, "duty"),
        run.col("disp_mm"),
        r,
        ambient_c=amb,
        rig=rig,
        pulse=pulse,
        pulse_us=pulse_us,
        source=str(path),
        wire=wire,
        settle_s=settle,
    )


def window(data: FitData, t0_s: float, t1_s: float) -> FitData:
    """The frames of ``data`` with t0_s <= t <= t1_s (noise levels kept)."""
    from dataclasses import replace

    keep = (data.t_s >= t0_s) & (data.t_s <= t1_s)
    idx = np.nonzero(keep)[0]
    if len(idx) < 20:
        raise FitError(
            f"{data.source}: window {t0_s:g}..{t1_s:g} s holds {len(idx)} frames, expected >= 20"
        )
    a, b = int(idx[0]), int(idx[-1]) + 1
    return replace(
        data,
        t_s=data.t_s[a:b],
        duty_eff=data.duty_eff[a : b - 1],
        duty_pwm=data.duty_pwm[a:b],
        disp_mm=data.disp_mm[a:b] - data.disp_mm[a],
        r_ohm=data.r_ohm[a:b],
        source=f"{data.source}[{t0_s:g}:{t1_s:g} s]",
    )


def first_cycle_end_s(data: FitData) -> float:
    """End of the first heating cycle: the first time, after the duty first rose, that it
    rises again from its lowest value (the next pulse or triangle); the run's end if never."""
    d = data.duty_pwm
    on = np.nonzero(d > d.min())[0]
    if len(on) == 0:
        return float(data.t_s[-1])
    i = int(on[0])
    low = np.nonzero(d[i:] == d.min())[0]
    if len(low) == 0:
        return float(data.t_s[-1])
    j = i + int(low[0])
    again = np.nonzero(d[j:] > d.min())[0]
    return float(data.t_s[j + int(again[0]) - 1]) if len(again) else float(data.t_s[-1])
