"""The pulse ladder: which pulse to try next, and which one to keep (pure).

The thesis chose each wire's heating time as the shortest full-voltage pulse
that gives the full stroke. The ladder finds it on the wire:

1. pulses from ``first_fraction`` of the heat budget (to the nearest ``resolution_s``,
   at least one ``resolution_s``; ``first_s`` when given), ``step_s`` longer each, while the stroke still
   grows (a pulse's stroke more than ``growth`` above every shorter pulse's, or
   no stroke yet), never reaching the heat budget; while no pulse has moved the
   wire by ``min_stroke_mm`` yet, each pulse is twice the last (if that is more).
   When the longest pulse is a major loop but still grew, the pulse
   ``resolution_s`` below it is tried first: if that one gives the same stroke
   (within ``growth``), the stroke has stopped growing without a longer pulse;
2. once it stops growing, the *candidate* is the shortest pulse that
   ``identify`` accepts as a major loop and whose stroke is within ``growth``
   of the largest stroke (the thesis's 2 % rule);
3. pulses ``resolution_s`` apart are then tried just below the candidate
   until the pulse below it misses the rule (so the heating time is resolved
   to ``resolution_s`` without stepping the whole ladder that finely).

When the stroke still grows at the longest pulse on the grid, one more pulse is
tried at the *edge* of the budget: ``edge_margin_s`` under it, to ``edge_step_s``
(a budget of 5.42 s between the grid's 5 and 5.5 s gives a 5.3 s pulse). A wire
whose stroke is still growing at that pulse, the longest the budget allows,
stops the ladder (:class:`LadderDecision` ``budget``): its loop needs more heat
than the budget grants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class LadderRules:
    first_s: float | None = None
    first_fraction: float = 0.3
    step_s: float = 1.0
    resolution_s: float = 0.5
    growth: float = 0.02
    min_stroke_mm: float = 0.05
    edge_margin_s: float = 0.1
    edge_step_s: float = 0.05


@dataclass(frozen=True)
class PulseResult:
    """What one ladder pulse gave.

    Attributes
    ----------
    heat_s : s
    stroke_mm : mm, peak displacement over the pre-heating level
    major : bool, identify accepted the loop
    note : str, identify's refusal (or '')
    """

    heat_s: float
    stroke_mm: float
    major: bool
    note: str = ""


@dataclass(frozen=True)
class LadderDecision:
    """``next``: try ``heat_s``; ``done``: keep ``heat_s``; ``budget`` / ``failed``: stop,
    ``why`` says so."""

    kind: str
    heat_s: float = math.nan
    why: str = ""


def _grid(x: float, res: float) -> float:
    return round(round(x / res) * res, 6)


def longest_pulse_s(budget_s: float, rules: LadderRules) -> float:
    """The longest pulse on the ladder's grid strictly below ``budget_s``."""
    k = math.ceil(budget_s / rules.resolution_s - 1e-9) - 1
    return round(k * rules.resolution_s, 6)


def edge_pulse_s(budget_s: float, rules: LadderRules) -> float:
    """The longest pulse the budget allows off the grid: ``edge_margin_s`` under the
    budget (two samples at 20 Hz: the budget stops a run one sample before its limit),
    down to a multiple of ``edge_step_s``; 0 when that is not past the grid's top."""
    k = math.floor((budget_s - rules.edge_margin_s) / rules.edge_step_s + 1e-9)
    edge = round(k * rules.edge_step_s, 6)
    return edge if edge > longest_pulse_s(budget_s, rules) + 1e-9 else 0.0


def first_pulse_s(budget_s: float, rules: LadderRules) -> float:
    """The ladder's first pulse: ``first_s``, else ``first_fraction`` of the budget on the
    grid (at least one grid step). 0.3 of the budget heats the wire well inside it and
    skips the pulses too short to move any wire whose loop fits the budget. (The budget
    counts the latent heat of a wire with a preset, which makes it about 30 % longer
    than the estimate without it; 0.3 of it is about the third of that estimate the
    ladder started from before the latent heat was counted.)"""
    if rules.first_s is not None:
        return rules.first_s
    return max(rules.resolution_s, _grid(rules.first_fraction * budget_s, rules.resolution_s))


def candidate(results: list[PulseResult], rules: LadderRules) -> PulseResult | None:
    """The shortest major pulse whose stroke is within ``growth`` of the largest."""
    if not results:
        return None
    full = max(r.stroke_mm for r in results)
    ok = [r for r in sorted(results, key=lambda r: r.heat_s)
          if r.major and r.stroke_mm >= (1.0 - rules.growth) * full]
    return ok[0] if ok else None


def still_growing(results: list[PulseResult], rules: LadderRules) -> bool:
    """The longest pulse so far gave more stroke than every shorter one (by more than
    ``growth``), or no pulse has moved the wire yet."""
    by = sorted(results, key=lambda r: r.heat_s)
    if not by or max(r.stroke_mm for r in by) < rules.min_stroke_mm:
        return True
    if len(by) < 2:
        return True
    before = max(r.stroke_mm for r in by[:-1])
    return by[-1].stroke_mm > (1.0 + rules.growth) * before


def decide(results: list[PulseResult], budget_s: float, rules: LadderRules = LadderRules()
           ) -> LadderDecision:
    """Next step of the ladder given the pulses done so far (any order)."""
    top = longest_pulse_s(budget_s, rules)
    first = min(first_pulse_s(budget_s, rules), top)
    if first <= 0:
        return LadderDecision("budget", why=f"the heat budget {budget_s:g} s leaves no pulse")
    if not results:
        return LadderDecision("next", first)
    by = sorted(results, key=lambda r: r.heat_s)
    tried = {_grid(r.heat_s, rules.resolution_s) for r in by}
    longest = by[-1].heat_s
    if still_growing(by, rules):
        below = _grid(longest - rules.resolution_s, rules.resolution_s)
        if by[-1].major and below > 0 and below not in tried:
            # the longest pulse is a major loop yet still grew: the pulse just below it
            # may already give the same stroke, which settles the question without a
            # longer pulse (nearer the budget)
            return LadderDecision("next", below)
        step = rules.step_s
        if max(r.stroke_mm for r in by) < rules.min_stroke_mm:
            step = max(step, longest)  # nothing moved yet: double the pulse
        nxt = min(_grid(longest + step, rules.resolution_s), top)
        if nxt <= longest + 1e-9:
            edge = edge_pulse_s(budget_s, rules)
            if edge > longest + 1e-9:
                return LadderDecision("next", edge)
            s = by[-1].stroke_mm
            before = max([r.stroke_mm for r in by[:-1]], default=0.0)
            grew = f"{100 * (s / before - 1):+.1f} %" if before > 0 else "first stroke"
            return LadderDecision(
                "budget",
                why=f"the stroke still grows at the longest pulse the heat budget allows "
                    f"({longest:g} s < budget {budget_s:g} s: {s:.3f} mm, {grew} over the "
                    "shorter pulses): this wire needs longer heating than its budget; "
                    "commissioning stopped")
        return LadderDecision("next", nxt)
    c = candidate(by, rules)
    if c is None:
        # saturated, but no pulse within 2 % is a major loop: one step longer, if allowed
        nxt = min(_grid(longest + rules.resolution_s, rules.resolution_s), top)
        if nxt <= longest + 1e-9:
            notes = "; ".join(f"{r.heat_s:g} s: {r.note}" for r in by if r.note)
            return LadderDecision("failed", why="no pulse within the budget gave a major loop "
                                                f"with the full stroke ({notes})")
        return LadderDecision("next", nxt)
    below = _grid(c.heat_s - rules.resolution_s, rules.resolution_s)
    if below > 0 and below not in tried:
        return LadderDecision("next", below)
    return LadderDecision("done", c.heat_s, why=(
        f"shortest pulse within {100 * rules.growth:g} % of the largest stroke "
        f"({c.stroke_mm:.3f} of {max(r.stroke_mm for r in by):.3f} mm)"))


def planned_pulses(results: list[PulseResult], budget_s: float, rules: LadderRules) -> int:
    """A rough count of the pulses the ladder will take in all (for the progress line):
    the coarse steps to the budget while growing, else those done plus one refinement."""
    if not results or still_growing(results, rules):
        longest = max((r.heat_s for r in results), default=0.0)
        left = max(0, math.ceil((longest_pulse_s(budget_s, rules) - longest) / rules.step_s))
        # a wire usually saturates half way up the budget
        return len(results) + max(1, min(left, 2 + left // 2))
    return len(results) + 1
