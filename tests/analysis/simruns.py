"""Run directories for the analysis tests: synthetic traces and plant traces (with the model truth).

The plant traces come from :mod:`smarig.plant.experiments` (sampled like the
firmware: measurement pulse, 10-bit ADC, noise) and are written with the
real :class:`smarig.record.RunWriter`, so the analysis reads exactly what a
run directory holds; the model truth (xi, R, displacement) stays in the
returned :class:`Trace` for comparison.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from smarig.record import RunWriter
from smarig.record.writer import RowHead, RowTail, WireCells, frame_row
from smarig.signal import Calibration, StreamingButter

PWM = 255


def write_run(
    path: Path,
    t: np.ndarray,
    wires: list[str],
    *,
    taps_v: np.ndarray,
    duty_cmd: np.ndarray,
    disp_mm: np.ndarray,
    force_n: np.ndarray | None = None,
    ref_mm: np.ndarray | None = None,
    events: list[tuple[float, str, str]] = (),
    mode: str = "binary",
    r_shunt_ohm: float = 1.1,
    states: np.ndarray | None = None,
    summary: bool = True,
) -> Path:
    """Write frames.csv/events.csv/run.yaml/summary.json.

    taps_v : (n, w, 3) V; duty_cmd : (n, w) PWM counts commanded after each frame.
    """
    n, nw = duty_cmd.shape
    w = RunWriter(path, wires)
    w.write_meta(
        {
            "mode": mode,
            "wires": wires,
            "recipe": {
                "mode": mode,
                "rig": {"wires": [{"name": x, "r_shunt_ohm": r_shunt_ohm} for x in wires]},
                "filter": {"order": 3, "cutoff_hz": 2.0},
            },
        }
    )
    filters = [StreamingButter(3, 2.0, 1.0 / float(np.median(np.diff(t)))) for _ in wires]
    force_n = np.full(n, 3.27) if force_n is None else force_n
    applied = np.vstack([np.zeros((1, nw)), duty_cmd[:-1]])
    for i in range(n):
        cells = []
        for k in range(nw):
            v1, v2, v3 = taps_v[i, k]
            r = Calibration.resistance(v1, v2, v3, r_shunt_ohm)  # eq. 3-1, as the host computes it
            cells.append(WireCells(
                c1=round(v1 * 1023 / 5), c2=round(v2 * 1023 / 5), c3=round(v3 * 1023 / 5),
                v1=v1, v2=v2, v3=v3, r_raw_ohm=r, r_ohm=filters[k](r),
                duty=int(applied[i, k]), duty_cmd=int(duty_cmd[i, k]),
                volts=5.0 * applied[i, k] / PWM, state="" if states is None else states[i, k],
                r_ref_ohm=None))
        head = RowHead(t_s=t[i], seq=i, device_ms=int(round(t[i] * 1000)), flags=0)
        tail = RowTail(disp_counts=0, disp_mm=disp_mm[i], load_counts=0, force_n=force_n[i],
                       ref_mm=None if ref_mm is None else ref_mm[i], state="run")
        w.row(frame_row(head, cells, tail))
    for ev in events:
        w.event(*ev)
    w.close({"status": "success", "reason": "test", "frames": n} if summary else {})
    if not summary:
        (path / "summary.json").unlink()
    return path


def trace_run(
    path: Path,
    trace,
    wires: list[str],
    events: list[tuple[float, str, str]],
    r_shunt_ohm: float = 1.1,
) -> Path:
    """Write a :class:`smarig.plant.experiments.Trace` as a run directory (counts -> volts as the host does)."""
    taps_v = trace.taps_counts.astype(float) * 5.0 / 1023.0
    duty = np.rint(trace.duty * PWM)
    return write_run(
        path,
        trace.t_s,
        wires,
        taps_v=taps_v,
        duty_cmd=duty,
        disp_mm=trace.disp_mm - trace.disp_mm[0],
        force_n=trace.force_n,
        events=events,
        r_shunt_ohm=r_shunt_ohm,
    )
