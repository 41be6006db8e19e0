"""Safety interlocks checked on every frame (configured in the recipe's ``interlocks``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from smarig.errors import InterlockTripped
from smarig.recipe.schema import InterlockCfg


@dataclass
class _WireWatch:
    full_since: float | None = None
    bad_r_since: float | None = None


class Interlocks:
    """Per-frame checks; :meth:`check` raises :class:`InterlockTripped`.

    - ``max_full_power``: a wire commanded at or above ``full_power_duty`` for
      longer than ``max_full_power_s`` without a break.
    - ``resistance_range``: a measurable (finite) filtered resistance outside
      ``[r_min_ohm, r_max_ohm]`` for longer than ``r_out_of_range_s``: a broken
      wire, a loose tap or a short.

    The device-silence interlock is the runner's (it needs the wall clock).
    """

    def __init__(self, cfg: InterlockCfg, wires: list[str]) -> None:
        self.cfg = cfg
        self.wires = wires
        self._w = [_WireWatch() for _ in wires]

    def check(self, t_s: float, duties_cmd: tuple[int, ...], r_ohm: tuple[float, ...]) -> None:
        cfg = self.cfg
        for k, w in enumerate(self._w):
            if duties_cmd[k] >= cfg.full_power_duty:
                if w.full_since is None:
                    w.full_since = t_s
                elif t_s - w.full_since > cfg.max_full_power_s:
                    raise InterlockTripped(
                        f"interlock max_full_power: {self.wires[k]} heated at duty >= "
                        f"{cfg.full_power_duty} for {t_s - w.full_since:.1f} s "
                        f"(limit interlocks.max_full_power_s = {cfg.max_full_power_s:g} s)"
                    )
            else:
                w.full_since = None
            r = r_ohm[k]
            if math.isfinite(r) and not cfg.r_min_ohm <= r <= cfg.r_max_ohm:
                if w.bad_r_since is None:
                    w.bad_r_since = t_s
                elif t_s - w.bad_r_since > cfg.r_out_of_range_s:
                    raise InterlockTripped(
                        f"interlock resistance_range: {self.wires[k]} resistance {r:.3f} ohm "
                        f"outside {cfg.r_min_ohm:g}..{cfg.r_max_ohm:g} ohm for "
                        f"{t_s - w.bad_r_since:.1f} s: check the wire, its taps and the shunt"
                    )
            else:
                w.bad_r_since = None
