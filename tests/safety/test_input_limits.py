"""Recipe input limits: size and alias expansion bounded before parsing, errors that
never print unbounded input, inf/nan refused where a finite limit is meant."""

from __future__ import annotations

import time

import pytest

from smarig.errors import RecipeError
from smarig.recipe import load_recipe
from smarig.recipe.loader import MAX_RECIPE_BYTES

BASE = "mode: binary\nrig: {wires: [{name: sma1, preset: sma1}]}\n"


def _laughs(levels: int = 9, key: str = "lol") -> str:
    lines = [f'{key}0: &{key}0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        prev = f"*{key}{i - 1}"
        lines.append(f"{key}{i}: &{key}{i} [{', '.join([prev] * 9)}]")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("where", ["top", "inside a key the schema checks"])
def test_billion_laughs_is_refused_at_once(tmp_path, where):
    text = BASE + _laughs() if where == "top" else BASE + "controller:\n  heat_s:\n" + "".join(
        "    " + ln + "\n" for ln in _laughs().splitlines())
    p = tmp_path / "laughs.yaml"
    p.write_text(text)
    t0 = time.process_time()
    with pytest.raises(RecipeError, match="expands to more than") as exc:
        load_recipe(p)
    assert time.process_time() - t0 < 2.0  # CPU time: bounded before anything is built
    assert len(str(exc.value)) < 300


def test_a_recursive_alias_is_refused(tmp_path):
    p = tmp_path / "rec.yaml"
    p.write_text(BASE + "controller: &c {x: *c}\n")
    with pytest.raises(RecipeError, match="expands to more than"):
        load_recipe(p)


def test_an_oversized_recipe_is_refused_before_reading(tmp_path):
    p = tmp_path / "big.yaml"
    p.write_text(BASE + "description: " + "x" * (MAX_RECIPE_BYTES + 10) + "\n")
    with pytest.raises(RecipeError, match="more than a recipe may have"):
        load_recipe(p)


def test_errors_show_a_bounded_excerpt_of_a_large_bad_value(tmp_path):
    p = tmp_path / "long.yaml"
    p.write_text(BASE + "controller: {heat_s: [" + ", ".join(["1"] * 5000) + "]}\n")
    with pytest.raises(RecipeError) as exc:
        load_recipe(p)
    assert "controller.heat_s" in str(exc.value) and len(str(exc.value)) < 400


@pytest.mark.parametrize("key", [
    "interlocks.r_max_ohm", "interlocks.r_out_of_range_s", "interlocks.max_full_power_s",
    "interlocks.silence_timeout_s", "controller.heat_s", "rig.heat_budget.max_temp_c",
])
@pytest.mark.parametrize("value", [".inf", ".nan", "-.inf"])
def test_inf_and_nan_are_refused_where_a_finite_limit_is_meant(tmp_path, key, value):
    p = tmp_path / "r.yaml"
    p.write_text(BASE)
    with pytest.raises(RecipeError, match=key.replace(".", r"\.")):
        load_recipe(p, overrides=[f"{key}={value}"])


def test_watchdog_is_capped_at_one_second(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_text(BASE)
    assert load_recipe(p, overrides=["rig.watchdog_ms=1000"]).recipe.rig.watchdog_ms == 1000
    with pytest.raises(RecipeError, match=r"rig\.watchdog_ms.*1000"):
        load_recipe(p, overrides=["rig.watchdog_ms=10000"])


def test_validate_names_a_filter_cutoff_the_sample_rate_cannot_carry(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_text(BASE)
    with pytest.raises(RecipeError, match=r"filter\.cutoff_hz \(12 Hz\) must be below half"):
        load_recipe(p, overrides=["filter.cutoff_hz=12"])
