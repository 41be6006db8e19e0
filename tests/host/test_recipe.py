
import pytest

from _shared import ROOT
from smarig.errors import RecipeError
from smarig.recipe import load_recipe


def _is_recipe(path):
    """Recipes have a rig (fragments such as rigs/phase_resistances.yaml are included by them)."""
    import yaml

    data = yaml.safe_load(path.read_text()) or {}
    return "rig" in data or "include" in data


CONFIGS = sorted(p for p in (ROOT / "configs").glob("*.yaml") if _is_recipe(p))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_every_shipped_recipe_validates(path):
    loaded = load_recipe(path)
    assert loaded.mode and loaded.recipe.rig.wires


def test_binary_contract_keys():
    loaded = load_recipe(ROOT / "configs/binary.yaml")
    c = loaded.controller
    assert (c.heat_start_s, c.heat_s, c.volts) == (5, 5, 5.0)
    assert loaded.recipe.duration_s == 90  # long enough for analyze
    assert [w.preset for w in loaded.recipe.rig.wires] == ["sma1"]


def write(tmp_path, text, name="r.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = """
mode: binary
rig:
  wires: [{name: sma1, preset: sma1}]
controller: {heat_s: 5}
"""


BROKEN = [
    ("controller: {heat_s: fast}", "controller.heat_s", "valid number"),
    ("controller: {heat_s: 5, bogus: 1}", "controller.bogus", "unknown key"),
    ("controller: {volts: 9}", "controller.volts", "less than or equal to 5"),
    ("duration_s: -3", "duration_s", "greater than 0"),
    ("rig: {wires: [{name: sma1, r_shunt_ohm: abc}]}", "rig.wires[0].r_shunt_ohm", "valid number"),
    ("rig: {wires: []}", "rig.wires", "at least 1"),
    ("rig: {wires: [{name: a}, {name: a}]}", "rig", "unique"),
    ("rig: {wires: [{name: sma1}], sample_rate_hz: 500}", "rig.sample_rate_hz", "less than or equal to 100"),
    ("interlocks: {r_min_ohm: 3, r_max_ohm: 2}", "interlocks", "below r_max_ohm"),
    ("controller: {wires: [nope]}", "controller.wires[0]", "no wire named 'nope'"),
    ("controller: {cycles: 3}", "controller", "needs period_s"),
    ("filtr: {order: 3}", "filtr", "unknown key"),
]


@pytest.mark.parametrize("patch,where,what", BROKEN)
def test_broken_recipes_name_file_and_key(tmp_path, patch, where, what):
    import yaml

    from smarig.recipe import deep_merge

    data = deep_merge(yaml.safe_load(GOOD), yaml.safe_load(patch))
    p = write(tmp_path, yaml.safe_dump(data))
    with pytest.raises(RecipeError) as exc:
        load_recipe(p)
    msg = str(exc.value)
    assert msg.startswith(str(p)), msg
    assert f": {where}" in msg and what in msg, msg


def test_yaml_syntax_error_has_line(tmp_path):
    p = write(tmp_path, "mode: binary\nrig:\n  wires: [\n")
    with pytest.raises(RecipeError, match=r"r\.yaml:\d+:\d+: YAML syntax error"):
        load_recipe(p)


def test_missing_file_and_wrong_mode(tmp_path):
    with pytest.raises(RecipeError, match="no such recipe file"):
        load_recipe(tmp_path / "nope.yaml")
    with pytest.raises(RecipeError, match="is a 'binary' recipe, not 'profile'"):
        load_recipe(write(tmp_path, GOOD), mode="profile")


def test_set_overrides_validated_and_marked(tmp_path):
    p = write(tmp_path, GOOD)
    loaded = load_recipe(p, overrides=["controller.heat_s=3", "rig.wires[0].r_shunt_ohm=1.2"])
    assert loaded.controller.heat_s == 3
    assert loaded.recipe.rig.wires[0].r_shunt_ohm == 1.2
    assert loaded.data["controller"]["heat_s"] == 3
    with pytest.raises(RecipeError, match=r"controller\.heat_s \(from --set\): input should be a valid number"):
        load_recipe(p, overrides=["controller.heat_s=fast"])
    with pytest.raises(RecipeError, match="expected KEY=VALUE"):
        load_recipe(p, overrides=["controller.heat_s"])


def test_include_merges_fragment_and_recipe_wins(tmp_path):
    write(tmp_path, "controller: {heat_s: 7, volts: 4.0}\n", "frag.yaml")
    p = write(tmp_path, "include: frag.yaml\n" + GOOD)
    loaded = load_recipe(p)
    assert loaded.controller.heat_s == 5 and loaded.controller.volts == 4.0
    write(tmp_path, "include: loop.yaml\n", "loop.yaml")
    with pytest.raises(RecipeError, match="includes itself"):
        load_recipe(write(tmp_path, "include: loop.yaml\n" + GOOD, "top.yaml"))
