"""Shared by the commissioning tests: commission through the CLI, then PRFC with the fragment.

``prfc_recipe`` is configs/prfc.yaml with its ``include`` pointed at another fragment
(the shipped recipe includes configs/rigs/sim-sma.yaml and carries no wire constants of
its own); nothing else changes.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import yaml

from _shared import CONFIGS
from smarig.analysis.runs import analyze_cycles
from smarig.recipe import load_recipe
from smarig.record import read_run
from smarig.runner import Runner

UNLIKE = Path(__file__).with_name("unlike_wire.yaml")
UNLIKE_RIG = (f"rig.wires=[{{name: sma1, preset: sma1}}, "
              f"{{name: sma2, preset: 'file:{UNLIKE}'}}]")




def device_s(text: str) -> float:
    """The ``rig device time N s`` figure the command prints."""
    line = next(ln for ln in text.splitlines() if ln.startswith("rig device time"))
    return float(line.split()[3])


def prfc_recipe(tmp: Path, fragment: Path, name: str = "prfc.yaml") -> Path:
    doc = yaml.safe_load((CONFIGS / "prfc.yaml").read_text(encoding="utf-8"))
    doc["include"] = str(fragment.resolve())
    # the shipped recipe takes both from its fragment; none may be left to mask this one's
    doc["controller"]["heating"].pop("heat_s_per_wire", None)
    doc["controller"]["hold"].pop("first_duty_per_wire", None)
    p = tmp / name
    p.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return p


def prfc_figures(recipe: Path, fragment: Path, out: Path, port: str = "sim://",
                 overrides=()) -> dict[str, dict[str, float]]:
    """Run PRFC; per wire the floors' figures against the binary cycle of the wire's chosen
    commissioning pulse (a binary pulse at the commissioned heating time)."""
    loaded = load_recipe(recipe, overrides=list(overrides))
    res = Runner(loaded, port, out, command_line=["test"]).run()
    assert res.status == "success", res.reason
    run = read_run(out)
    cycles: dict[str, list] = {}
    for c in analyze_cycles(run):
        if c.figures is not None:
            cycles.setdefault(c.cycle.wire, []).append(c)
    sections = yaml.safe_load(fragment.read_text(encoding="utf-8"))["commissioned"]
    figs = {}
    for w in loaded.recipe.wire_names():
        chosen = read_run(sections[w]["provenance"]["runs"]["chosen"])
        (b,) = [c.figures for c in analyze_cycles(chosen) if c.figures is not None]
        mine = cycles[w]
        # each wire's last cycle is left out: its tail mixes with the other's final
        # release (tests/control/test_prfc_sim.py)
        mean = float(np.mean([c.figures.cycle_s for c in mine[:-1]]))
        bound = b.T_ab_s + b.T_bc_s + b.T_df_s
        figs[w] = {"binary_s": b.cycle_s, "prfc_s": mean, "bound_s": bound,
                   "gain": (b.cycle_s - mean) / b.cycle_s, "from_bound": abs(mean - bound) / bound,
                   "max_t_cd_s": max(c.figures.T_cd_s for c in mine), "cycles": len(mine),
                   "cuts": sum(1 for e in run.events if e["kind"] == "cut")}
    print("PRFC with the commissioned fragment:", figs)
    return figs


def assert_floors(figs: dict[str, dict[str, float]], cycles: int) -> None:
    """The PRFC floors, per wire: cycle >= 20 % shorter than binary, within 10 % of the
    latency-free bound, latency after release <= 4 s."""
    for w, f in figs.items():
        assert f["cuts"] == 0, (w, f)
        assert f["cycles"] >= cycles - 1, (w, f)
        assert f["gain"] >= 0.20, (w, f)
        assert f["from_bound"] <= 0.10, (w, f)
        assert f["max_t_cd_s"] <= 4.0, (w, f)


def run_commission(tmp: Path, port: str = "sim://", *args: str) -> dict:
    """``smarig commission`` through the CLI entry point; its output captured."""
    from smarig.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["commission", "--port", port, "--out", str(tmp / "rig.yaml"),
                   "--work", str(tmp / "work"), *args])
    return {"rc": rc, "out": out.getvalue(), "err": err.getvalue(),
            "fragment": tmp / "rig.yaml", "work": tmp / "work", "tmp": tmp}
