"""Live status during ``smarig run``: plain log lines (not a terminal) or quiet."""

from __future__ import annotations

import math
import sys
from typing import Any

from smarig.runner import Snapshot


def _fmt_r(r: float) -> str:
    return "  -   " if not math.isfinite(r) else f"{r:.4f}"


class PlainStatus:
    """One line every ``every_s`` seconds of device time, on stderr."""

    def __init__(self, every_s: float = 5.0, stream=None) -> None:
        self.every_s = every_s
        self.stream = stream or sys.stderr
        self._next = 0.0

    def on_start(self, info: dict[str, Any]) -> None:
        print(f"run {info['mode']} on {info['port']} -> {info['run_dir']}", file=self.stream)

    def on_frame(self, snap: Snapshot) -> None:
        if snap.t_s < self._next:
            return
        self._next = snap.t_s + self.every_s
        wires = " ".join(
            f"{w}[{s} R={_fmt_r(r)} d={d}]"
            for w, s, r, d in zip(snap.wires, snap.states, snap.r_ohm, snap.duties, strict=False)
        )
        print(
            f"t={snap.t_s:7.1f}/{snap.duration_s:g}s {wires} disp={snap.disp_mm:+.3f}mm "
            f"F={snap.force_n:.2f}N frames={snap.frames} bad={snap.bad_frames}",
            file=self.stream,
        )

    def on_end(self, summary: dict[str, Any]) -> None:
        pass


def make_observer(quiet: bool = False):
    if quiet:
        return None
    return PlainStatus()
