"""PNG figures of run directories, like the thesis's (matplotlib, Agg canvas, no pyplot).

:func:`plot_run` writes every figure that fits the run:

- ``timeseries.png``: heating voltage, resistance raw and filtered, displacement
  (points a, b, c, d, f of each analysed cycle) and force against time;
- ``states.png``: controller states as a strip;
- ``r_disp_loop.png``: resistance-displacement loop with the phase resistances
  (runs with an analysed cycle: a closed-loop run's are those its recipe used,
  a binary run's those ``identify`` reads when the loop is major);
- ``v_disp_loops.png``: displacement-voltage loops (profile runs).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

from smarig.errors import AnalysisError
from smarig.plots.compare import plot_compare
from smarig.plots.loops import plot_r_disp_loop, plot_v_disp_loops
from smarig.plots.timeseries import plot_states, plot_time_series
from smarig.record import RunData

log = logging.getLogger(__name__)


def used_phase_resistances(run: RunData) -> dict[str, SimpleNamespace]:
    """The phase resistances of the run's recipe (``controller.phase_resistances``, what a
    PRFC or PRDFC run used), by wire; empty for a run without them."""
    pr = run.run_meta.controller.get("phase_resistances") or {}
    keys = ("r_mf_ohm", "r_as_ohm", "r_af_ohm", "r_ms_ohm")
    return {w: SimpleNamespace(wire=w, **{k: float(p[k]) for k in keys})
            for w, p in pr.items()
            if isinstance(p, dict) and all(isinstance(p.get(k), int | float) for k in keys)}


def _no_progress(path: Path) -> None:
    pass


def plot_run(run: RunData, out_dir: str | Path, analysis: dict | None = None,
             progress: Callable[[Path], None] = _no_progress) -> list[Path]:
    """Write the figures of ``run`` into ``out_dir`` and return their paths.

    ``analysis`` is the ``smarig analyze`` document (computed when not given; a run that cannot be
    analysed still gets its time plots). ``progress(path)`` is called before each figure.
    """
    from smarig.analysis.identify import identify_run
    from smarig.analysis.runs import analyze_run

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if len(run.t) < 2:
        raise AnalysisError(f"{run.path}: expected at least 2 frames to plot, got {len(run.t)}")
    if analysis is None:
        try:
            analysis = analyze_run(run)
        except AnalysisError as exc:
            log.warning("%s: plotting without analysis: %s", run.path, exc)
            analysis = {"cycles": []}
    cycles = list(analysis.get("cycles", []))
    progress(out / "timeseries.png")
    paths = [plot_time_series(run, out / "timeseries.png", cycles)]
    progress(out / "states.png")
    paths.append(plot_states(run, out / "states.png"))
    if cycles:
        phase: dict = used_phase_resistances(run)  # a closed-loop run: the values it used
        for w in {c["wire"] for c in cycles} - set(phase):
            try:
                phase.update({p.wire: p for p in identify_run(run, wires=[w])})
            except AnalysisError as exc:
                log.info("%s: no phase resistances for %s: %s", run.path, w, exc)
                phase[w] = str(exc)
        progress(out / "r_disp_loop.png")
        paths.append(plot_r_disp_loop(run, out / "r_disp_loop.png", cycles, phase))
    if run.mode == "profile":
        progress(out / "v_disp_loops.png")
        paths.append(plot_v_disp_loops(run, out / "v_disp_loops.png"))
    return paths


__all__ = [
    "used_phase_resistances",
    "plot_compare",
    "plot_r_disp_loop",
    "plot_run",
    "plot_states",
    "plot_time_series",
    "plot_v_disp_loops",
]
