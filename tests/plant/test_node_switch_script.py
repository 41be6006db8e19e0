"""benchmarks/node_switch.py's parts that need no runs: the node copy of the recipes and
the table it prints."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _module():
    spec = importlib.util.spec_from_file_location("node_switch", ROOT / "benchmarks" / "node_switch.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_copy_runs_every_recipe_on_the_node_wires(tmp_path):
    from smarig.recipe import load_recipe

    ns = _module()
    ns.scratch_configs(tmp_path)
    shipped = sorted(p.name for p in (ROOT / "configs").glob("*.yaml"))
    assert sorted(p.name for p in tmp_path.glob("*.yaml")) == shipped
    assert (tmp_path / "rigs" / "sim-sma.yaml").exists()  # the recipes' include resolves
    for name in ("prfc.yaml", "prdfc_step.yaml", "displacement_ramp.yaml"):
        text = (tmp_path / name).read_text()
        assert not re.search(r"preset: sma[12]\b", text)
        rec = load_recipe(tmp_path / name)
        assert [w.preset for w in rec.recipe.rig.wires] == ["sma1_nodes", "sma2_nodes"]


def test_the_table_names_a_stopped_run_and_the_floors():
    ns = _module()
    res = {
        "seed": 3, "prdfc_set": ["controller.stall_s=1"],
        "commission": {"rc": 0, "device_s": 956.0, "error": ""},
        "prfc": {"sma1": {"mean_cycle_s": 42.0, "binary_cycle_s": 53.7, "gain_pct": 21.8,
                          "max_T_cd_s": 3.4},
                 "sma2": None},
        "runs": {"prfc": {"rc": 0, "status": "success"},
                 "prdfc_square": {"rc": 1, "status": "failed (interlock heat_budget)"}},
        "prdfc": {"step": {"status": "success", "rmse_ratio": 1.24, "rmse_mm": (0.349, 0.282),
                           "cooling_s": (48.6, 44.2), "earlier_s": -4.4},
                  "ramp": {"status": "success", "rmse_ratio": 0.9, "rmse_mm": (0.045, 0.05)},
                  "square": {"status": "failed (interlock heat_budget)"}},
    }
    md = ns.markdown(res)
    assert "| commissioning, both wires | 956 s of device time | 900 s |" in md
    assert "42.0 s against 53.7 s: 21.8 %, 3.40 s | 20 %, 4 s" in md
    assert "(-4.4 s earlier) | 1.5; 2 s earlier |" in md
    assert "| PRDFC square | failed (interlock heat_budget) | |" in md
    assert "| prdfc_square run | rc 1: failed (interlock heat_budget) | |" in md


def test_wire_set_gives_both_node_wires_the_fields_and_the_recipes_name_them(tmp_path):
    from smarig.plant.params import PRESETS, load_preset_file
    from smarig.recipe import load_recipe

    ns = _module()
    names = ns.wire_files(tmp_path, ("alpha_a_per_k=5e-6", "latent_heat_j_kg=12100"))
    for w in ("sma1", "sma2"):
        p = load_preset_file(names[w][len("file:"):])
        base = PRESETS[f"{w}_nodes"]
        assert p.alpha_a_per_k == 5e-6 and p.latent_heat_j_kg == 12100.0
        assert p.as_c == base.as_c and p.n_nodes == base.n_nodes  # the rest is the node wire's
    ns.scratch_configs(tmp_path / "configs", names)
    rec = load_recipe(tmp_path / "configs" / "prfc.yaml")
    assert [w.preset for w in rec.recipe.rig.wires] == [names["sma1"], names["sma2"]]
    base = ns.binary_baseline(names)
    plain = ns.binary_baseline()
    # less thermal contraction: the SMA1 pulse's maximum (after the creep) changes
    assert abs(base["sma1"].max_disp_mm - plain["sma1"].max_disp_mm) > 0.01


def test_presets_dir_needs_both_node_wires(tmp_path):
    ns = _module()
    with pytest.raises(SystemExit, match="no sma1_nodes.yaml"):
        ns.measure(tmp_path / "work", 0, (), presets=tmp_path)
