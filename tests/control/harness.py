"""In-process closed loop over the plant, through the runner's own per-frame path.

taps (3 ADC conversions, rounded mean) -> :class:`smarig.runner.frame.FrameProcessor`
(eq. 3-1, StreamingButter of 3rd order, 2 Hz at 20 Hz, the controller; no
interlocks or heat budget) -> duties, applied for the next tick, with the
firmware's 1.1 ms measurement pulse folded into each wire's duty.
Used by the tests until ``sim://`` runs end to end, and to cross-check it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from smarig.plant import Rig, tap_counts
from smarig.runner.frame import FrameProcessor
from smarig.signal import Calibration, StreamingButter, WireCalibration
from smarig.types import Flags, Frame

DT_S = 0.05
PULSE_S = 0.0011


@dataclass
class Trace:
    """Recorded run: arrays per frame (wire index second)."""

    wires: list[str]
    t: list[float] = field(default_factory=list)
    r: list[tuple[float, ...]] = field(default_factory=list)
    duty: list[tuple[int, ...]] = field(default_factory=list)
    disp: list[float] = field(default_factory=list)
    contraction: list[tuple[float, ...]] = field(default_factory=list)
    temp: list[tuple[float, ...]] = field(default_factory=list)
    states: list[tuple[str, ...]] = field(default_factory=list)
    r_ref: list[tuple[float | None, ...]] = field(default_factory=list)
    ref_mm: list[float | None] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t": np.asarray(self.t),
            "r": np.asarray(self.r, dtype=float),
            "duty": np.asarray(self.duty, dtype=float),
            "disp": np.asarray(self.disp),
            "contraction": np.asarray(self.contraction),
            "temp": np.asarray(self.temp),
            "ref_mm": np.asarray([np.nan if v is None else v for v in self.ref_mm]),
            "r_ref": np.asarray(
                [[np.nan if v is None else v for v in row] for row in self.r_ref], dtype=float
            ),
        }


def run_closed_loop(controller, presets=("sma1", "sma2"), duration_s=60.0, ambient_c=24.0,
                    seed=1, noise=True, stop_when_done=True, split_pulse=False,
                    settle_s=90.0) -> Trace:
    """Run ``controller`` against a fresh simulated rig for ``duration_s`` of device time.

    With ``split_pulse`` a tick whose duties changed is stepped in two pieces,
    the measurement pulses (every wire fully on for its 1.1 ms) and the rest
    at the commanded duties, as the emulated firmware does (it steps the plant
    at every duty change).
    """
    rig = Rig.from_presets(list(presets), ambient_c=ambient_c, seed=seed, noise=noise)
    n = rig.n_wires
    if settle_s > 0:  # as sim:// does: the wires warm up under the measurement pulses
        rig.step(settle_s, [PULSE_S / DT_S] * n)
    cal = Calibration(wires=tuple(WireCalibration(w, 1.1) for w in presets))
    proc = FrameProcessor(cal, [StreamingButter(3, 2.0, 20.0) for _ in range(n)], controller)
    tr = Trace(wires=list(presets))
    duties = (0,) * n
    prev = duties
    steps = int(round(duration_s / DT_S))
    for i in range(steps + 1):
        if i and split_pulse and duties != prev:
            span = n * PULSE_S
            rig.step(span, [d / 255 + (1 - d / 255) / n for d in duties])
            rig.step(DT_S - span, [d / 255 for d in duties])
        elif i:
            rig.step(DT_S, [d / 255 + (1 - d / 255) * PULSE_S / DT_S for d in duties])
        t = i * DT_S
        taps = [tap_counts(rig, k, True) for k in range(n)]
        disp_c = rig.adc(rig.displacement_volts())
        # the load cell is not read (a read draws sensor noise, which would change every
        # later sample of the seeded rig): load count 0, a force no controller uses
        step = proc.step(Frame(i, int(round(t * 1000)), Flags.PULSE, tuple(taps), disp_c, 0,
                               duties), t)  # fmt: skip
        out = step.output
        prev = duties
        duties = step.duties
        r_f, disp = step.sample.r_ohm, step.sample.disp_mm
        truth = rig.truth()
        tr.t.append(t)
        tr.r.append(r_f)
        tr.duty.append(duties)
        tr.disp.append(disp)
        tr.contraction.append(truth.contraction_mm)
        tr.temp.append(truth.temperature_c)
        tr.states.append(out.states)
        tr.r_ref.append(out.r_ref_ohm or (None,) * n)
        tr.ref_mm.append(out.ref_mm)
        if out.done and stop_when_done:
            break
    tr.events = controller.events()
    return tr
