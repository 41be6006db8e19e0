"""A wire unlike either simulated wire (tests/commission/unlike_wire.yaml: transformation
As, Af 10 % lower, Ms, Mf 10 % higher, convection +15 %): commissioned, it meets PRFC's floors with no
constant typed by hand."""

from __future__ import annotations

import pytest
import yaml
from helpers import UNLIKE_RIG, assert_floors, prfc_figures, prfc_recipe, run_commission

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def unlike(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("commission_unlike")
    res = run_commission(tmp, "sim://", "--set", UNLIKE_RIG, "--no-report")
    assert res["rc"] == 0, res["err"]
    return res


def test_the_unlike_wire_gets_its_own_constants(unlike, sim_commissioned):
    mine = yaml.safe_load(unlike["fragment"].read_text())["commissioned"]["sma2"]
    sma2 = yaml.safe_load(sim_commissioned["fragment"].read_text())["commissioned"]["sma2"]
    print("unlike wire:", {k: mine[k] for k in ("heat_s", "hold_duty")},
          "sma2:", {k: sma2[k] for k in ("heat_s", "hold_duty")})
    # a warmer Ms and more convection: not sma2's hold (the preset is really unlike)
    assert abs(mine["hold_duty"] - sma2["hold_duty"]) > 0.1 * sma2["hold_duty"]
    assert "unlike_wire.yaml" in mine["provenance"]["port"]


def test_prfc_on_the_unlike_wire_meets_the_floors(unlike, tmp_path):
    frag = unlike["fragment"]
    figs = prfc_figures(prfc_recipe(tmp_path, frag), frag, tmp_path / "prfc",
                        overrides=[UNLIKE_RIG])
    assert_floors(figs, cycles=5)
