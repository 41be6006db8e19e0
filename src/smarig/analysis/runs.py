"""Per-wire, per-cycle figures of a recorded run (``smarig analyze``).

A *heating cycle* of a wire runs from its heating on to the next heating on
of the same wire (or the end of the run). Its times come from events.csv:

- ``heat_on`` / ``heat_off``: full heating starts / stops (binary, PRFC);
- ``release``: the wire's power is cut for cooling after a hold (PRFC); a
  cycle without one is released at heating off.

A cycle also ends where another wire starts heating after this one was
released. Its figures use the trace from ``PRE_S`` (5 s) before its heating
on (the baseline and the noise level) to its end.

A run without such events (an old or foreign run directory) falls back to the
edges of the commanded duty ``<wire>_duty_cmd``: on where it rises from 0,
off where it returns to 0 (not for ``profile`` runs, whose waveforms touch
0 V between triangles: they have no binary cycles).

The displacement sensor sees the sum of all wires. For a run with several
wires, the trace handed to :func:`smarig.analysis.cycle.cycle_figures` for a
wire is the total displacement with some increments left out: those made
while *another* wire was heating, and those made while this wire was *held*
(from its heating off to its release), unless this wire was heating at the
same time. In binary runs heated one after the other and in PRFC (the other
wires are cold or held while one heats; while a wire is held, the others
heat, settle and extend) that leaves the wire's own rise and its extension
after release. Its settling from R_af to R_ms during the hold is not visible
on the total (another wire moves at the same time), so the held level counts
as the cycle's maximum, and the other wire's settling right after a release
(a few hundredths of a mm) is counted with this wire's extension. Wires
heated at the same time cannot be separated; their figures are then those of
the total displacement (logged as a warning).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from smarig.analysis.cycle import CycleFigures, cycle_figures
from smarig.analysis.energy import cycle_energy_j
from smarig.errors import AnalysisError
from smarig.record import RunData

log = logging.getLogger(__name__)

HEAT_ON, HEAT_OFF, RELEASE = "heat_on", "heat_off", "release"
OPEN_LOOP_MODES = ("profile",)  # modes whose duty edges are not heating cycles
PRE_S = 5.0  # pre-heating window of a cycle (baseline and noise level), s


@dataclass(frozen=True)
class HeatingCycle:
    """Times of one heating cycle of one wire.

    Attributes
    ----------
    wire : str
    heat_on_s, heat_off_s : float, s
        Full heating on and off.
    release_s : float, s
        Power cut for cooling (= heat_off_s unless the wire was held).
    end_s : float, s
        Next heating on of this wire, or the end of the run.
    source : str
        ``events`` or ``duty`` (where the times came from).
    """

    wire: str
    heat_on_s: float
    heat_off_s: float
    release_s: float
    end_s: float
    source: str = "events"


def _events_of(run: RunData, wire: str, kind: str) -> list[float]:
    return sorted(
        float(e["t_s"]) for e in run.events if e.get("wire") == wire and e.get("kind") == kind
    )


def _duty_edges(t: np.ndarray, duty: np.ndarray) -> tuple[list[float], list[float]]:
    on = np.nan_to_num(duty, nan=0.0) > 0
    d = np.diff(on.astype(int))
    rises = [float(t[i + 1]) for i in np.nonzero(d == 1)[0]]
    falls = [float(t[i + 1]) for i in np.nonzero(d == -1)[0]]
    if on[0]:
        rises.insert(0, float(t[0]))
    return rises, falls


def find_cycles(run: RunData) -> list[HeatingCycle]:
    """Heating cycles of every wire of ``run``, ordered by wire then time.

    Raises
    ------
    AnalysisError
        The run has no frames.
    """
    t = run.t
    if len(t) < 2:
        raise AnalysisError(f"{run.path}: expected at least 2 frames, got {len(t)}")
    t_end = float(t[-1])
    out: list[HeatingCycle] = []
    for w in run.wires:
        ons, offs = _events_of(run, w, HEAT_ON), _events_of(run, w, HEAT_OFF)
        releases = _events_of(run, w, RELEASE)
        source = "events"
        if not ons and run.mode in OPEN_LOOP_MODES:
            continue  # a waveform's returns to 0 V are not binary heating cycles
        if not ons:
            col = f"{w}_duty_cmd" if f"{w}_duty_cmd" in run.columns else f"{w}_duty"
            if col not in run.columns:
                continue
            ons, offs = _duty_edges(t, run.columns[col])
            releases = []
            source = "duty"
        for i, on in enumerate(ons):
            nxt = ons[i + 1] if i + 1 < len(ons) else t_end
            off = next((x for x in offs if on < x <= nxt), None)
            if off is None:
                log.warning(
                    "%s: wire %s heated from %.2f s with no heating off before %.2f s: skipped",
                    run.path,
                    w,
                    on,
                    nxt,
                )
                continue
            rel = next((x for x in releases if off <= x <= nxt), off)
            out.append(HeatingCycle(w, on, off, rel, nxt, source))
    # A cycle also ends where another wire starts heating after this one was released
    # (binary runs heating wires one after the other; PRFC heats the released wire
    # first), or where another wire is released (the end of a PRFC programme releases
    # the last held wire, whose extension must not be read as this wire's tail).
    ends = []
    for c in out:
        later = [
            o.heat_on_s for o in out if o.wire != c.wire and c.release_s < o.heat_on_s < c.end_s
        ] + [
            o.release_s
            for o in out
            if o.wire != c.wire and o.release_s > o.heat_off_s and c.release_s < o.release_s < c.end_s
        ]
        ends.append(
            HeatingCycle(
                c.wire, c.heat_on_s, c.heat_off_s, c.release_s, min([c.end_s, *later]), c.source
            )
        )
    return ends


def _active_intervals(cycles: list[HeatingCycle], wire: str) -> list[tuple[float, float]]:
    return [(c.heat_on_s, c.heat_off_s) for c in cycles if c.wire == wire]


def wire_displacement(
    t: np.ndarray, disp: np.ndarray, cycles: list[HeatingCycle], wire: str
) -> np.ndarray:
    """The part of the total displacement attributed to ``wire``, mm (module docstring).

    Increments are dropped while another wire heats, and while ``wire`` itself is held
    (heating off to release), unless ``wire`` is heating at the same time.
    """
    others = [(c.heat_on_s, c.heat_off_s) for c in cycles if c.wire != wire]
    if not others:
        return disp
    own = _active_intervals(cycles, wire)
    held = [
        (c.heat_off_s, c.release_s) for c in cycles if c.wire == wire and c.release_s > c.heat_off_s
    ]
    mid = 0.5 * (t[1:] + t[:-1])

    def inside(ivs: list[tuple[float, float]]) -> np.ndarray:
        m = np.zeros(len(mid), dtype=bool)
        for a, b in ivs:
            m |= (mid >= a) & (mid < b)
        return m

    own_heat = inside(own)
    mask = (inside(others) | inside(held)) & ~own_heat
    if np.any(inside(others) & own_heat):
        log.warning(
            "wire %s heated while another wire heated: its figures use the total displacement "
            "over those periods",
            wire,
        )
    inc = np.diff(np.nan_to_num(disp, nan=0.0))
    inc[mask] = 0.0
    return np.concatenate([[disp[0]], disp[0] + np.cumsum(inc)])


@dataclass(frozen=True)
class CycleResult:
    """Figures of one cycle plus its energy, or why it could not be analysed."""

    cycle: HeatingCycle
    figures: CycleFigures | None
    energy_j: float | None
    error: str = ""

    def as_dict(self) -> dict[str, object]:
        """The ``smarig analyze`` JSON object of this cycle (the keys of docs/analysis.md, plus ``b_s``, ``energy_j``)."""
        if self.figures is None:
            raise AnalysisError(
                f"cycle of {self.cycle.wire} at {self.cycle.heat_on_s:.2f} s: {self.error}"
            )
        d: dict[str, object] = {"wire": self.cycle.wire}
        d.update({k: round(v, 4) for k, v in self.figures.as_dict().items()})
        d["energy_j"] = None if self.energy_j is None else round(self.energy_j, 3)
        return d


def analyze_cycles(run: RunData, cycles: list[HeatingCycle] | None = None) -> list[CycleResult]:
    """Thesis figures (:func:`cycle_figures`) and heating energy of each heating cycle of ``run``."""
    cycles = find_cycles(run) if cycles is None else cycles
    t = run.t
    disp = run.col("disp_mm")
    ok = np.isfinite(disp) & np.isfinite(t)
    results = []
    traces: dict[str, np.ndarray] = {}
    for c in cycles:
        if c.wire not in traces:
            traces[c.wire] = wire_displacement(t[ok], disp[ok], cycles, c.wire)
        try:
            energy = cycle_energy_j(run, c.wire, c.heat_on_s, c.end_s)
        except AnalysisError as exc:
            log.info("no energy for %s at %.2f s: %s", c.wire, c.heat_on_s, exc)
            energy = None
        tt, yy = t[ok], traces[c.wire]
        keep = tt >= c.heat_on_s - PRE_S
        try:
            fig = cycle_figures(tt[keep], yy[keep], c.heat_on_s, c.heat_off_s, c.release_s, c.end_s)
        except AnalysisError as exc:
            results.append(CycleResult(c, None, energy, str(exc)))
            continue
        results.append(CycleResult(c, fig, energy))
    return results


def analyze_run(run: RunData) -> dict[str, Any]:
    """The ``smarig analyze --json`` document of ``run`` (its keys are documented in docs/analysis.md).

    Keys: ``run`` (directory), ``mode``, ``status`` (summary.json, or
    ``incomplete``), ``cycles`` (analysed cycles), ``skipped`` (cycles that
    could not be analysed, with the reason) and ``tracking`` (closed-loop
    figures, ``{}`` for a run without a displacement reference).
    """
    from smarig.analysis.tracking import infeasible_windows, tracking_figures

    results = analyze_cycles(run)
    tracking: dict[str, Any] = {}
    if "ref_mm" in run.columns and np.any(np.isfinite(run.columns["ref_mm"])):
        tracking = tracking_figures(run.t, run.col("disp_mm"), run.col("ref_mm"),
                                    exclude=infeasible_windows(run.events)).as_dict()
    return {
        "run": str(run.path),
        "mode": run.mode,
        "status": run.summary.get("status", "incomplete"),
        "cycles": [r.as_dict() for r in results if r.figures is not None],
        "skipped": [
            {"wire": r.cycle.wire, "heat_on_s": round(r.cycle.heat_on_s, 4), "reason": r.error}
            for r in results
            if r.figures is None
        ],
        "tracking": tracking,
    }
