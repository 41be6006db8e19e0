"""Synthetic run directories from a known wire: the test bench of the fit, without a serial link.

:func:`synth_run` steps a :class:`smarig.plant.Rig` the way the emulated
firmware does (:mod:`smarig.sim.firmware`: taps as the rounded mean of three
10-bit conversions during the measurement pulse, the pulse's on-time folded
into the duty, the laser read at the tick; with the pulse off, the taps read
with the MOSFET on with probability duty / 255, the PWM phase the tick falls
on, seeded, so the resistance is measured only then and is nan otherwise, as
eq. 3-1 by :class:`smarig.signal.calibration.Calibration`) with a command that takes effect at
the tick it was computed for, and writes frames.csv / run.yaml like the host
(:mod:`smarig.record`): each frame goes through the run loop's own per-frame path
(:class:`smarig.runner.frame.FrameProcessor`, the duty schedule in the controller's
place), with the resistance filtered by the thesis's 3rd-order 2 Hz Butterworth. It is what ``smarig run ... --port sim://`` records, minus
the serial link's few-millisecond command latency.

Heating inputs: :func:`binary_duty` (chapter 3) and :func:`triangles_duty`
(chapter 6 identification profile).
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from pathlib import Path

from smarig import __version__
from smarig.control import Output, Sample
from smarig.fit.data import DEFAULT_PULSE_US
from smarig.plant import Rig, RigParams, WireParams, tap_counts
from smarig.record.writer import RunWriter
from smarig.runner.frame import FrameProcessor
from smarig.signal import Calibration, StreamingButter, WireCalibration
from smarig.types import PWM_MAX, SUPPLY_V, Flags, Frame

DutyFn = Callable[[float], float]


def binary_duty(
    heat_on_s: float, heat_s: float, volts: float = SUPPLY_V, supply_v: float = SUPPLY_V
) -> DutyFn:
    """Duty in [0, 1]: ``volts`` (PWM average of ``supply_v``) from ``heat_on_s`` for ``heat_s``."""
    eps = 1e-9

    def f(t: float) -> float:
        return volts / supply_v if heat_on_s - eps <= t < heat_on_s + heat_s - eps else 0.0

    return f


def triangles_duty(
    peaks_v: Sequence[float],
    slope_v_s: float,
    start_s: float = 5.0,
    supply_v: float = SUPPLY_V,
    rest_s: float = 0.0,
) -> DutyFn:
    """Duty of a train of triangles from 0 V to each peak and back at ``slope_v_s`` (V/s),
    each followed by ``rest_s`` seconds at 0 V (time for the wire to cool back to martensite)."""
    halves = [p / slope_v_s for p in peaks_v]

    def f(t: float) -> float:
        x = t - start_s
        if x < 0:
            return 0.0
        for peak, half in zip(peaks_v, halves, strict=True):
            if x < 2 * half:
                v = slope_v_s * x if x < half else peak - slope_v_s * (x - half)
                return max(v, 0.0) / supply_v
            x -= 2 * half + rest_s
            if x < 0:
                return 0.0
        return 0.0

    return f


def triangles_duration_s(
    peaks_v: Sequence[float], slope_v_s: float, start_s: float = 5.0, rest_s: float = 0.0
) -> float:
    """Length of :func:`triangles_duty`'s input, s."""
    return start_s + sum(2 * p / slope_v_s + rest_s for p in peaks_v)


class _Schedule:
    """Open-loop "controller" of a synthetic run: the duty schedule at each frame's tick.

    The schedule is read at ``i * sample_s`` for the i-th frame (the tick, unrounded)
    and rounded to 0..255 counts as the host does.
    """

    n_wires = 1

    def __init__(self, duty: DutyFn, sample_s: float) -> None:
        self.duty = duty
        self.sample_s = sample_s
        self.i = 0

    def update(self, sample: Sample) -> Output:
        t = self.i * self.sample_s
        self.i += 1
        cmd = int(round(PWM_MAX * min(max(self.duty(t), 0.0), 1.0)))
        return Output(duties=(cmd,), states=("",), state="")

    def events(self) -> list[dict]:
        return []


def synth_run(
    out_dir: str | Path,
    wire: WireParams,
    rig: RigParams,
    duty: DutyFn,
    duration_s: float,
    *,
    seed: int = 1,
    noise: bool = True,
    sample_s: float = 0.05,
    pulse_us: float = DEFAULT_PULSE_US,
    preset_name: str | None = None,
    mode: str = "synthetic",
    settle_s: float = 90.0,
) -> Path:
    """Simulate ``wire`` under ``duty(t)`` and write a run directory to ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
    wire : WireParams
        The "true" wire (its ambient is the run's ambient).
    rig : RigParams
    duty : callable t_s -> duty in [0, 1]
        Commanded duty, rounded to 0..255 counts as the host does.
    duration_s : float, s
    seed : int
        Sensor noise seed.
    noise : bool
    sample_s : float, s
        Sample period.
    pulse_us : float, µs
        Measurement pulse per sample (0 = pulse off: the taps are read with the MOSFET on
        with probability duty / 255, as the sim's firmware; the resistance is nan otherwise).
    preset_name : str, optional
        Recorded as the recipe's wire preset (rig constants then follow that preset).
    mode : str
        Recorded run mode.
    settle_s : float, s
        Idle time with measurement pulses before the first frame (as ``sim://``; recorded
        in run.yaml).

    Returns
    -------
    Path
        The run directory.
    """
    out = Path(out_dir)
    name = wire.name or "wire"
    plant = Rig([wire], rig, seed=seed, noise=noise)
    writer = RunWriter(out, [name])
    pulse = pulse_us > 0
    writer.write_meta(
        {
            "smarig_version": __version__,
            "mode": mode,
            "port": "synth (smarig.fit.synth)",
            "settle_s": settle_s if pulse else 0.0,
            "wires": [name],
            "hello": {"pulse": pulse, "pulse_us": pulse_us, "rate_hz": round(1 / sample_s)},
            "recipe": {
                "mode": mode,
                "duration_s": duration_s,
                "rig": {
                    "wires": [
                        {"name": name, "preset": preset_name, "r_shunt_ohm": rig.r_shunt_ohm}
                    ],
                    "ambient_c": wire.ambient_c,
                    "pulse": pulse,
                },
            },
        }
    )
    cal = Calibration(
        wires=(WireCalibration(name, rig.r_shunt_ohm),),
        vref_v=rig.adc_vref_v,
        adc_max=rig.adc_max_count,
        disp_mm_per_v=rig.laser_mm_per_v,
        load_n_per_v=rig.load_n_per_v,
        load_zero_v=rig.load_zero_v,
    )
    proc = FrameProcessor(cal, [StreamingButter(3, 2.0, 1.0 / sample_s)], _Schedule(duty, sample_s))
    n = int(round(duration_s / sample_s)) + 1
    frac = pulse_us * 1e-6 / sample_s
    if pulse and settle_s > 0:
        for _ in range(int(round(settle_s / sample_s))):
            plant.step(sample_s, [frac])
    applied = 0
    flags = Flags.PULSE if pulse else Flags.NONE
    phase = random.Random(seed + 7919)  # PWM phase of each tick with the pulse off
    for i in range(n):
        t = i * sample_s
        on = pulse or applied >= PWM_MAX or (applied > 0 and phase.random() * PWM_MAX < applied)
        taps = tap_counts(plant, 0, on)
        disp_c = plant.adc(plant.displacement_volts())
        load_c = plant.adc(plant.load_volts())
        frame = Frame(i, int(round(t * 1000)), flags, (taps,), disp_c, load_c, (applied,))
        step = proc.step(frame, round(t, 6))
        writer.row(step.row)
        applied = step.duties[0]
        if i < n - 1:
            d = applied / PWM_MAX
            plant.step(sample_s, [d + (1.0 - d) * frac if pulse else d])
    writer.close(
        {
            "status": "success",
            "reason": "synthetic",
            "frames": n,
            "bad_frames": 0,
            "duration_s": duration_s,
        }
    )
    return out
