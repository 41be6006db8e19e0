"""Progress and time left from the controller's plan, for every mode."""

from __future__ import annotations

import io
import re
import subprocess

import pytest
from cli_session import cli_env

from _shared import ROOT, smarig_argv
from smarig.cli.ui.plan import PRFC_TURN_S, Progress, RunPlan
from smarig.recipe import load_recipe
from smarig.runner import Snapshot

CONFIGS = ROOT / "configs"


def _plan(name: str, *overrides: str) -> RunPlan:
    return RunPlan.of(load_recipe(CONFIGS / name, overrides=list(overrides)))


def test_each_mode_plans_its_end_from_the_controller_not_the_cap():
    assert _plan("binary.yaml").end_s == 90 and _plan("binary.yaml").turns == 1
    prof = _plan("profile_ch6.yaml")
    # six triangles at 5.88e-3 V/s from 5 s, then the inner reversals (1790 s), within the
    # recipe's 5710 s
    assert 5600 < prof.end_s <= 5710
    step = _plan("prdfc_step.yaml")
    assert step.end_s == pytest.approx(165.0)  # reference end + cool_s (validate's check)
    assert step.cap_s == 200
    prfc = _plan("prfc.yaml")
    assert prfc.end_s is None and prfc.turns == 10 and prfc.cap_s == 1500
    assert _plan("prfc.yaml", "controller.cycles=2").turns == 4


def _snap(t, states):
    return Snapshot(t_s=t, duration_s=1500.0, wires=["sma1", "sma2"], states=states)


def test_prfc_counts_turns_and_refines_its_estimate():
    p = Progress(_plan("prfc.yaml"))
    p.feed(_snap(0.0, ("martensite", "martensite")))
    end, est = p.expected_end_s(0.0)
    assert est and end == pytest.approx(10 * PRFC_TURN_S)
    # turns as the wires take them on sim:// (configs/prfc.yaml): 2, 19.5, 68.7, 120.6 s
    seq = [
        (2.0, ("heating", "martensite")),
        (8.0, ("settling", "martensite")),
        (19.5, ("holding", "heating")),
        (25.0, ("released", "settling")),
        (68.7, ("heating", "holding")),
        (75.0, ("settling", "released")),
        (120.6, ("holding", "heating")),
    ]
    for t, st in seq:
        p.feed(_snap(t, st))
        p.feed(_snap(t + 0.05, st))  # same states: not a new turn
    assert p.label() == "turn 4 of 10"
    end, est = p.expected_end_s(121.0)
    assert est and end == pytest.approx(518, rel=0.03)  # the run ended at 518.2 s
    frac, text = p.text(121.0, lambda s: f"{s:.0f}")
    assert 0.2 < frac < 0.25 and text.startswith("elapsed 121 of ~") and "turn 4 of 10" in text


@pytest.mark.slow
def test_plain_lines_of_a_prfc_run_show_turns_and_the_estimated_end(tmp_path):
    p = subprocess.run(
        smarig_argv(
            "run",
            "prfc",
            "--port",
            "sim://",
            "--recipe",
            str(CONFIGS / "prfc.yaml"),
            "--out",
            str(tmp_path / "p"),
            "--plain",
            "--set",
            "controller.cycles=2",
        ),
        env=cli_env(),
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    ticks = re.findall(r"^t=\s*([\d.]+)/~(\d+)s turn(\d+)of4 ", p.stderr, re.M)
    assert len(ticks) > 10, p.stderr[:2000]
    end = float(re.search(r"device time ([\d.]+) s", p.stdout).group(1))
    # from the third turn on the estimate is within 10 % of the real end, never the 1500 s cap
    late = [(float(t), float(e)) for t, e, k in ticks if int(k) >= 3]
    assert late and all(abs(e - end) < 0.1 * end for _, e in late), (late, end)
    assert all(float(e) < 1500 for _, e, _ in ticks)


def test_rich_panel_uses_the_plan():
    from rich.console import Console

    from smarig.cli.ui.status import RichStatus

    view = RichStatus(console=Console(file=io.StringIO(), width=120), plan=_plan("prdfc_step.yaml"))
    view.info = {"mode": "prdfc", "port": "sim://", "run_dir": "r"}
    view._snap = Snapshot(t_s=33.0, duration_s=200.0, wires=["sma1", "sma2"])
    out = io.StringIO()
    Console(file=out, width=120).print(view._panel())
    assert "elapsed 33.0 s of 2:45, 2:12 left" in out.getvalue()
    assert " 20%" in out.getvalue()
