"""Commissioning through avrsim:// (the real firmware in simavr) for one wire, then PRFC
on avrsim:// with the fragment. sma1's section comes from the shared sim:// commissioning,
so this also exercises the merge: re-commissioning sma2 replaces only its section."""

from __future__ import annotations

import shutil

import pytest
import yaml
from helpers import assert_floors, device_s, prfc_figures, prfc_recipe, run_commission

pytestmark = [pytest.mark.slow, pytest.mark.firmware]


def test_commission_and_prfc_through_the_firmware(sim_commissioned, tmp_path):
    frag = tmp_path / "rig.yaml"
    shutil.copy(sim_commissioned["fragment"], frag)
    before = yaml.safe_load(frag.read_text())["commissioned"]
    res = run_commission(tmp_path, "avrsim://", "--wires", "sma2", "--no-report")
    assert res["rc"] == 0, res["err"]
    print(f"sma2 on avrsim://: {device_s(res['out']):.0f} s of device time")
    after = yaml.safe_load(frag.read_text())["commissioned"]
    assert after["sma1"] == before["sma1"]
    assert after["sma2"]["provenance"]["firmware"].startswith("smarig")
    assert "avrsim" in after["sma2"]["provenance"]["port"]
    assert "~ sma2." in res["out"]  # what changed is shown
    figs = prfc_figures(prfc_recipe(tmp_path, frag), frag, tmp_path / "prfc", "avrsim://",
                        overrides=["controller.cycles=3", "duration_s=600"])
    assert_floors(figs, cycles=3)
