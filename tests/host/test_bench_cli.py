"""``smarig bench --json``: the contract keys, sane values and the targets verdict.

Speed itself is not asserted (machines differ; docs/cli.md has the measured figures)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from smarig.cli import main
from smarig.cli.cmd_bench import TARGETS


@pytest.mark.slow
def test_bench_json_has_the_issue_keys_and_a_verdict_per_target(capsys):
    assert main(["bench", "--json", "--duration", "30"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("loop_speedup", "frame_p99_ms", "plant_speedup", "batch_wire_seconds_per_s",
                "frame_p50_ms", "parse_us_per_frame"):
        assert out[key] > 0, key
    assert out["loop_frames"] == 601 and out["loop_wires"] == 2  # 30 s at 20 Hz, both ends
    assert out["frame_p50_ms"] <= out["frame_p99_ms"]
    assert set(out["targets_met"]) == set(TARGETS)
    for key, (op, target) in TARGETS.items():
        assert out["targets_met"][key] == (out[key] >= target if op == ">=" else out[key] < target)


ROOT = Path(__file__).resolve().parents[2]


def test_bench_list_names_every_script_of_benchmarks_with_its_first_line(capsys):
    assert main(["bench", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    listed = {ln.split()[0]: ln for ln in lines}
    scripts = sorted(p.stem for p in (ROOT / "benchmarks").glob("*.py"))
    assert len(scripts) >= 10 and set(scripts) | {"sim"} == set(listed)
    assert "Byte-identity check of recorded runs" in listed["byte_identity"]


def test_bench_name_runs_that_script_with_its_arguments_from_the_repository(capfd):
    assert main(["bench", "byte_identity", "--help"]) == 0
    out = capfd.readouterr().out
    assert "usage: byte_identity.py" in out and "--compare" in out


@pytest.mark.parametrize("argv, says", [
    (["bench", "no_such_bench"], "no benchmark 'no_such_bench' (known: sim, byte_identity"),
    (["bench", "--json", "byte_identity"], "--json and --check are the speed bench's"),
], ids=["unknown name", "json with a name"])
def test_bench_name_misuse_is_a_usage_error(argv, says, capsys):
    assert main(argv) == 2
    assert says in capsys.readouterr().err
