"""RunMeta: run.yaml read back as a typed record."""

import pytest
import yaml

from smarig.errors import AnalysisError
from smarig.record import RunMeta

META = {
    "smarig_version": "0.9.1",
    "mode": "prfc",
    "port": "sim://?seed=2&settle_s=30",
    "start_time": "2026-12-17T22:00:00+00:00",
    "recipe_file": "configs/prfc.yaml",
    "hello": {"firmware": "smarig-mega", "pulse_us": 1100},
    "recipe": {
        "rig": {"ambient_c": 22.5, "wires": [{"name": "sma1", "r_shunt_ohm": 1.1}, "junk",
                                             {"name": "sma2", "preset": "sma2"}]},
        "filter": {"cutoff_hz": 1.5},
        "controller": {"phase_resistances": {"sma1": {"r_mf_ohm": 1.5}}},
    },
}


def test_fields_and_sections_of_a_written_run_yaml(tmp_path):
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(META), encoding="utf-8")
    m = RunMeta.read(tmp_path)
    assert (m.mode, m.port, m.recipe_file, m.smarig_version) == (
        "prfc", "sim://?seed=2&settle_s=30", "configs/prfc.yaml", "0.9.1")
    assert m.start_time == "2026-12-17T22:00:00+00:00" and m.settle_s is None
    assert m.hello["pulse_us"] == 1100 and m.rig["ambient_c"] == 22.5
    assert [w["name"] for w in m.wires] == ["sma1", "sma2"]  # a non-mapping entry is skipped
    assert m.wire("sma2") == {"name": "sma2", "preset": "sma2"} and m.wire("sma9") == {}
    assert m.filter["cutoff_hz"] == 1.5
    assert m.controller["phase_resistances"]["sma1"]["r_mf_ohm"] == 1.5
    assert m.raw == META


def test_a_missing_or_empty_run_yaml_reads_as_empty(tmp_path):
    m = RunMeta.read(tmp_path)
    assert m == RunMeta() and m.mode is None and m.wires == [] and m.hello == {}
    (tmp_path / "run.yaml").write_text("", encoding="utf-8")
    assert RunMeta.read(tmp_path / "run.yaml") == RunMeta()
    assert RunMeta.from_dict({"hello": None, "recipe": "x"}).recipe == {}


def test_bad_settle_s_and_bad_yaml_name_the_file(tmp_path):
    assert RunMeta.from_dict({"settle_s": "30"}).settle_s == 30.0
    with pytest.raises(AnalysisError, match=r"r/run.yaml: settle_s: expected a number, got 'soon'"):
        RunMeta.from_dict({"settle_s": "soon"}, "r/run.yaml")
    (tmp_path / "run.yaml").write_text("mode: [prfc\n", encoding="utf-8")
    with pytest.raises(AnalysisError, match="run.yaml: not YAML"):
        RunMeta.read(tmp_path)
