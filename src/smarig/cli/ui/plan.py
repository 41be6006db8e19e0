"""Progress and time left of a run, from the controller's plan rather than the
``duration_s`` cap (docs/cli.md, "Progress").

- binary: the run lasts ``duration_s``; pulses are counted (``pulse k of n``);
- profile: the waveform's end (``controller.start_s`` + the segments), capped by
  ``duration_s``;
- prdfc, displacement: the reference's end plus ``cool_s``, capped;
- prfc: ``cycles`` heating turns per wire, counted as the wires enter their
  heating state. Its length is not known in advance (each turn ends when a
  wire settles); the expected end is the latest turn's start plus the turns
  left times the mean spacing of the turns from the second on (the second
  wire heats as soon as the first settles), plus the last turn's heating and
  cooling (``PRFC_LAST_TURNS`` turn spacings). Before three turns have been
  seen it uses ``PRFC_TURN_S`` per turn. Both constants come from a
  ``sim://`` run of configs/prfc.yaml (the figures are in docs/cli.md, the
  progress table). The time shown is marked as an estimate (``~``).

:class:`Progress` is fed every frame (cheap: it compares the wire states with
the previous frame's) and answers ``(elapsed, expected end, label)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

PRFC_TURN_S = 50.0  # s per heating turn before any is measured (sim://, configs/prfc.yaml)
PRFC_LAST_TURNS = 1.9  # the last turn's heating and cooling, in turn spacings (same run)


@dataclass(frozen=True)
class RunPlan:
    """What the recipe says about the run's length."""

    mode: str
    cap_s: float  # duration_s: the run stops here at the latest
    end_s: float | None = None  # planned end (binary, profile, tracking); None for prfc
    turns: int | None = None  # heating turns in all (prfc: cycles x wires; binary: pulses)
    turn_word: str = "cycle"

    @classmethod
    def of(cls, loaded: Any) -> RunPlan:
        """The plan of a loaded recipe (smarig.recipe.LoadedRecipe)."""
        mode = loaded.mode
        c = loaded.controller
        cap = float(loaded.recipe.duration_s)
        n_wires = len(loaded.recipe.rig.wires)
        if mode == "binary":
            return cls(mode, cap, cap, int(c.cycles), "pulse")
        if mode == "profile":
            from smarig.control.waveform import build

            w = build([s.model_dump() for s in c.segments], start_s=c.start_s)
            return cls(mode, cap, min(cap, float(w.end_s)))
        if mode in ("prdfc", "displacement", "tracking"):
            from smarig.recipe.closed_loop import reference_of

            ref = c.reference
            if ref.kind in ("table", "segments"):
                return cls(mode, cap, None)
            end = float(reference_of(ref).end_s) + float(c.cool_s)
            return cls(mode, cap, min(cap, end))
        if mode == "prfc":
            wires = len(c.wires) if getattr(c, "wires", None) else n_wires
            return cls(mode, cap, None, int(c.cycles) * wires, "turn")
        return cls(mode, cap, None)


class Progress:
    """Counts heating turns from the snapshots and estimates the run's end."""

    def __init__(self, plan: RunPlan | None) -> None:
        self.plan = plan
        self._states: tuple[str, ...] = ()
        self.turn_starts: list[float] = []

    def feed(self, snap: Any) -> None:
        states = snap.states
        if states == self._states:
            return
        prev = self._states or ("",) * len(states)
        for old, new in zip(prev, states, strict=False):
            if new == "heating" and old != "heating":
                self.turn_starts.append(float(snap.t_s))
        self._states = tuple(states)

    def expected_end_s(self, t_s: float) -> tuple[float | None, bool]:
        """(expected end in device seconds, is it an estimate)."""
        p = self.plan
        if p is None:
            return None, False
        if p.end_s is not None:
            return p.end_s, False
        if p.mode == "prfc" and p.turns:
            starts = self.turn_starts
            n = len(starts)
            if not starts:
                return min(p.cap_s, max(t_s, 0.0) + p.turns * PRFC_TURN_S), True
            # the second wire heats as soon as the first has settled (all start cold), so
            # the spacing is measured from the second turn on
            spacing = (starts[-1] - starts[1]) / (n - 2) if n >= 3 else PRFC_TURN_S
            end = starts[-1] + (max(0, p.turns - n) + PRFC_LAST_TURNS) * spacing
            return min(p.cap_s, max(end, t_s)), True
        return None, False

    def label(self) -> str:
        """``turn 3 of 10`` (prfc), ``pulse 1 of 1`` (binary), or ""."""
        p = self.plan
        if p is None or not p.turns:
            return ""
        k = min(len(self.turn_starts), p.turns)
        return f"{p.turn_word} {k} of {p.turns}"

    def text(self, t_s: float, fmt: Any) -> tuple[float | None, str]:
        """(fraction done or None, ``elapsed 1:05 of ~8:40, ~7:35 left``)."""
        end, est = self.expected_end_s(t_s)
        lab = self.label()
        if end is None or not math.isfinite(end) or end <= 0:
            return None, f"elapsed {fmt(t_s)}" + (f", {lab}" if lab else "")
        tilde = "~" if est else ""
        done = min(t_s, end)
        s = f"elapsed {fmt(t_s)} of {tilde}{fmt(end)}, {tilde}{fmt(max(0.0, end - t_s))} left" + (
            f", {lab}" if lab else ""
        )
        return done / end, s
