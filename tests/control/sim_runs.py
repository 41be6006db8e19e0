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
                                               f"controller.heat_s={heat_s}", "duration_s=150"])


def identify_wires(tmp: Path, wires=("sma1", "sma2"), heat_times=(3, 3.5, 4, 4.5, 5, 5.5, 6)):
    """Per wire: the shortest binary pulse identify accepts as a major loop, its run and values."""
    out = {}
    for w in wires:
        for hs in heat_times:
            r = binary_run(w, hs, tmp / f"binary_{w}_{hs}")
            try:
                (ph,) = identify_run(r, wires=[w])
            except AnalysisError:
                continue
            out[w] = (hs, r, ph)
            break
        else:
            raise AssertionError(f"identify accepted no binary pulse of {w} among {heat_times} s")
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
