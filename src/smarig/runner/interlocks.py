"""Safety interlocks checked on every frame (configured in the recipe's ``interlocks``)."""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

from smarig.errors import InterlockTripped
from smarig.recipe.schema import InterlockCfg

_MOSTLY_BAD_LINES = 10  # more than half of this many lines bad trips bad_lines at once


@dataclass
class _WireWatch:
    full_since: float | None = None
    bad_r_since: float | None = None
    no_r_since: float | None = None


class Interlocks:
    """Per-frame checks; :meth:`check` raises :class:`InterlockTripped`.

    - ``max_full_power``: a wire commanded at or above ``full_power_duty`` for
      longer than ``max_full_power_s`` without a break.
    - ``resistance_range``: a measurable (finite) filtered resistance outside
      ``[r_min_ohm, r_max_ohm]`` for longer than ``r_out_of_range_s``: a broken
      wire, a loose tap or a short.
    - ``no_resistance``: no measurable resistance on a wire, in frames whose
      taps were read with the MOSFET on (``measured``), for longer than
      ``r_out_of_range_s``: no current flows where the recipe says the wire is
      (wrong channel, open circuit, a tap channel with nothing on it).
    - ``bad_lines`` (:meth:`check_lines`): more than ``max_bad_line_fraction``
      of the device's lines bad over the last ``bad_line_window`` lines, or more
      than half of them bad once 10 lines came (checked on every frame and on
      every empty poll, so lines that never make a frame still count).

    The device-silence interlock is the runner's (it needs the wall clock).
    """

    def __init__(self, cfg: InterlockCfg, wires: list[str]) -> None:
        self.cfg = cfg
        self.wires = wires
        self._w = [_WireWatch() for _ in wires]
        self._lines: collections.deque[tuple[int, int]] = collections.deque([(0, 0)])

    def check_lines(self, lines: int, bad_lines: int) -> None:
        """Trip when the share of bad lines over the recent window is too high.

        ``lines`` and ``bad_lines`` are the reader's running totals.
        """
        cfg = self.cfg
        hist = self._lines
        hist.append((lines, bad_lines))
        while len(hist) > 1 and lines - hist[1][0] >= cfg.bad_line_window:
            hist.popleft()
        n0, b0 = hist[0]
        n, b = lines - n0, bad_lines - b0
        mostly_bad = n >= _MOSTLY_BAD_LINES and 2 * b > n  # do not wait for a full window
        if mostly_bad or (n >= cfg.bad_line_window and b > cfg.max_bad_line_fraction * n):
            raise InterlockTripped(
                f"interlock bad_lines: {b} of the device's last {n} lines were bad "
                f"(limit interlocks.max_bad_line_fraction = {cfg.max_bad_line_fraction:g}): "
                "wrong protocol or baud rate, a noisy cable, or a sketch printing another format"
            )

    def check(
        self,
        t_s: float,
        duties_cmd: tuple[int, ...],
        r_ohm: tuple[float, ...],
        measured: bool = False,
        r_raw: tuple[float, ...] | None = None,
    ) -> None:
        cfg = self.cfg
        for k, w in enumerate(self._w):
            if measured and r_raw is not None:
                if math.isfinite(r_raw[k]):
                    w.no_r_since = None
                elif w.no_r_since is None:
                    w.no_r_since = t_s
                elif t_s - w.no_r_since > cfg.r_out_of_range_s:
                    raise InterlockTripped(
                        f"interlock no_resistance: no current measured in {self.wires[k]} for "
                        f"{t_s - w.no_r_since:.1f} s although its taps were read with the MOSFET "
                        "on: check that the wire is on the channel the recipe names "
                        "(rig.channels), its taps and its supply"
                    )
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
