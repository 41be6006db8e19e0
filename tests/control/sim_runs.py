"""Runs through the real runner on ``sim://`` and the real analysis, for the closed-loop tests.

The phase resistances are identified at test time (binary runs + ``identify``),
so the tests follow the simulated wires as the plant is calibrated.
"""

from __future__ import annotations

import json
from pathlib import Path

from smarig.analysis.identify import identify_run
from smarig.analysis.runs import analyze_cycles
from smarig.errors import AnalysisError
from smarig.recipe import load_recipe
from smarig.record import read_run
from smarig.runner.loop import Runner

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
TWO_WIRES = "rig.wires=[{name: sma1, preset: sma1}, {name: sma2, preset: sma2}]"
PORT = "sim://?ambient=24"


def run(recipe: Path, out: Path, overrides=(), mode: str | None = None):
    loaded = load_recipe(recipe, mode=mode, overrides=list(overrides))
    res = Runner(loaded, PORT, out, command_line=["test"]).run()
    assert res.status == "success", res.reason
    return read_run(out)


def binary_run(wire: str, heat_s: float, out: Path):
    return run(CONFIGS / "binary.yaml", out, [TWO_WIRES, f"controller.wires=[{wire}]",
                                               f"controller.heat_s={heat_s}", "duration_s=150",
                                               # the sweep heats past the thesis's pulses on
                                               # purpose: explicit heat-budget override
                                               "rig.heat_budget.max_temp_c=200"])


def identify_wires(tmp: Path, wires=("sma1", "sma2"), heat_times=(3, 3.5, 4, 4.5, 5, 5.5, 6)):
    """Per wire: the heating time of its major loop, its run and values.

    As the thesis chose its heating times (chapter 3: the shortest pulse that
    gives the full stroke): among the pulses identify accepts, the shortest whose
    stroke is within 2 % of the largest accepted stroke. identify alone cannot tell
    a pulse that stops just short of Af from a complete one when R flattens there
    (SMA1 4 s on some noise seeds: stroke 0.74 mm against 0.875 mm); the stroke can.
    """
    out = {}
    for w in wires:
        accepted = []
        for hs in heat_times:
            r = binary_run(w, hs, tmp / f"binary_{w}_{hs}")
            try:
                (ph,) = identify_run(r, wires=[w])
            except AnalysisError:
                continue
            accepted.append((hs, r, ph))
        if not accepted:
            raise AssertionError(f"identify accepted no binary pulse of {w} among {heat_times} s")
        full = max(ph.stroke_mm for _, _, ph in accepted)
        out[w] = next(a for a in accepted if a[2].stroke_mm >= 0.98 * full)
    return out


def phase_override(ident) -> str:
    doc = {w: {"r_mf_ohm": p.r_mf_ohm, "r_as_ohm": p.r_as_ohm, "r_af_ohm": p.r_af_ohm,
               "r_ms_ohm": p.r_ms_ohm, "stroke_mm": p.stroke_mm} for w, (_, _, p) in ident.items()}
    return "controller.phase_resistances=" + json.dumps(doc)


def cycles_of(run_data):
    """Analysed cycles (figures not None), grouped by wire."""
    out: dict[str, list] = {}
    for c in analyze_cycles(run_data):
        if c.figures is not None:
            out.setdefault(c.cycle.wire, []).append(c)
    return out
