"""PNG figures of run directories, like the thesis's (matplotlib, Agg canvas, no pyplot).

:func:`plot_run` writes every figure that fits the run:

- ``timeseries.png``: heating voltage, resistance raw and filtered, displacement
  (points a, b, c, d, f of each analysed cycle) and force against time;
- ``states.png``: controller states as a strip;
- ``r_disp_loop.png``: resistance-displacement loop with the phase resistances
  (runs with an analysed cycle; corners only when the loop is major);
- ``v_disp_loops.png``: displacement-voltage loops (profile runs).
"""

from __future__ import annotations

import logging
from pathlib import Path

from smarig.errors import AnalysisError
from smarig.plots.compare import plot_compare
from smarig.plots.loops import plot_r_disp_loop, plot_v_disp_loops
from smarig.plots.timeseries import plot_states, plot_time_series
from smarig.record import RunData

log = logging.getLogger(__name__)


def plot_run(run: RunData, out_dir: str | Path, analysis: dict | None = None) -> list[Path]:
    """Write the figures of ``run`` into ``out_dir`` and return their paths.

    ``analysis`` is the ``smarig analyze`` document (computed when not given; a run that cannot be
    analysed still gets its time plots).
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
    paths = [
        plot_time_series(run, out / "timeseries.png", cycles),
        plot_states(run, out / "states.png"),
    ]
    if cycles:
        phase: dict = {}
        for w in {c["wire"] for c in cycles}:
            try:
                phase.update({p.wire: p for p in identify_run(run, wires=[w])})
            except AnalysisError as exc:
                log.info("%s: no phase resistances for %s: %s", run.path, w, exc)
                phase[w] = str(exc)
        paths.append(plot_r_disp_loop(run, out / "r_disp_loop.png", cycles, phase))
    if run.mode == "profile":
        paths.append(plot_v_disp_loops(run, out / "v_disp_loops.png"))
    return paths


__all__ = [
    "plot_compare",
    "plot_r_disp_loop",
    "plot_run",
    "plot_states",
    "plot_time_series",
    "plot_v_disp_loops",
]
