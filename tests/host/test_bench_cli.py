"""``smarig bench --json``: the contract keys, sane values and the targets verdict.

Speed itself is not asserted (machines differ; docs/cli.md has the measured figures)."""

from __future__ import annotations

import json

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
