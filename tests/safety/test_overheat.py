"""The overheat table, re-run: recipes that used to cook the simulated wire now end
with the heaters off before the wire passes 120 °C (the truth of the simulated plant,
read from the sim:// port), while the thesis's pulses and the shipped recipes run
unchanged. The heat budget is derived from the wire preset, so these limits hold
whatever the presets' calibration."""

from __future__ import annotations

from pathlib import Path

import pytest

from _shared import CONFIGS
from smarig.recipe import load_recipe
from smarig.runner import Runner
from smarig.transport import open_link

LIMIT_C = 120.0


class _TruthLink:
    """The runner's link, recording the simulated wires' true peak temperature."""

    def __init__(self, link) -> None:
        self._link = link
        self.peak = [-1e9] * 3

    def poll(self):
        items = self._link.poll()
        t = self._link.port.plant.truth().temperature_c
        self.peak = [max(a, b) for a, b in zip(self.peak, t, strict=False)]
        return items

    def __getattr__(self, name):
        return getattr(self._link, name)


def _run(tmp: Path, recipe: str, mode: str, *over: str, duration: float | None = None):
    loaded = load_recipe(CONFIGS / recipe, mode=mode, overrides=list(over))
    links: list[_TruthLink] = []

    def opener(url, **kw):
        links.append(_TruthLink(open_link(url, **kw)))
        return links[-1]

    res = Runner(loaded, "sim://?seed=1", tmp / "run", duration_s=duration, open_link=opener,
                 command_line=["test"]).run()
    return res, links[0].peak


TWO = "rig.wires=[{name: sma1, preset: sma1}, {name: sma2, preset: sma2}]"
TABLE = [
    pytest.param("binary.yaml", "binary", ("controller.heat_s=14",), 60, id="heat_s=14"),
    pytest.param("binary.yaml", "binary", ("controller.heat_s=14", "controller.period_s=14.1",
                                           "controller.cycles=40"), 600, id="cycles=40",
                 marks=pytest.mark.slow),
    pytest.param("binary.yaml", "binary", ("controller.heat_s=600", "controller.volts=4.45"),
                 700, id="volts=4.45", marks=pytest.mark.slow),
    # the full-power interlock loosened just past the pulse (validate refuses a
    # full-power pulse that reaches it), or its duty threshold raised above the
    # pulse's: only the heat budget is left to stop the heating
    pytest.param("binary.yaml", "binary", ("controller.heat_s=590",
                                           "interlocks.max_full_power_s=600"), 700,
                 id="max_full_power_s=600", marks=pytest.mark.slow),
    pytest.param("binary.yaml", "binary", ("controller.heat_s=600", "controller.volts=4.99",
                                           "interlocks.full_power_duty=255"), 700,
                 id="full_power_duty=255", marks=pytest.mark.slow),
    pytest.param("displacement_step.yaml", "displacement", ("controller.reference.level_mm=3",),
                 None, id="step 3 mm", marks=pytest.mark.slow),
    pytest.param("prfc.yaml", "prfc", ("controller.heating.heat_s_per_wire={}",
                                       "controller.phase_resistances.sma2.r_af_ohm=1.37",
                                       # no "R stopped falling" end: heat until R_af or the cut
                                       "controller.hysteresis_ohm=0.05"),
                 300, id="prfc unreachable R_af", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("recipe, mode, over, duration", TABLE)
def test_overheat_row_ends_with_heaters_off_below_the_limit(tmp_path, recipe, mode, over,
                                                           duration):
    res, peak = _run(tmp_path, recipe, mode, *over, duration=duration)
    assert res.status == "failed", res.reason
    assert res.summary["duties_zeroed"] is True
    assert max(peak) < LIMIT_C, f"true peak {max(peak):.1f} °C ({res.reason})"
    assert "heat_budget" in res.reason or "interlock" in res.reason, res.reason


@pytest.mark.parametrize("wire, heat_s", [("sma1", 5), ("sma2", 3)])
def test_the_thesis_pulses_pass_the_budget(tmp_path, wire, heat_s):
    res, peak = _run(tmp_path, "binary.yaml", "binary", TWO, f"controller.wires=[{wire}]",
                     f"controller.heat_s={heat_s}", duration=40)
    assert res.status == "success", res.reason
    hb = res.summary["heat_budget"][wire]
    # documented headroom (docs/operating.md): the budget allows about 1 s more at 5 V
    assert hb["max_full_power_s"] > heat_s + 0.5
    assert hb["peak_estimate_c"] < LIMIT_C


SHIPPED = [("binary.yaml", "binary"), ("profile_ch6.yaml", "profile"),
           ("displacement_step.yaml", "displacement"), ("displacement_ramp.yaml", "displacement"),
           ("displacement_square.yaml", "displacement"), ("prdfc_step.yaml", "prdfc"),
           ("prdfc_ramp.yaml", "prdfc"), ("prdfc_square.yaml", "prdfc"), ("prfc.yaml", "prfc")]


@pytest.mark.slow
@pytest.mark.parametrize("recipe, mode", SHIPPED, ids=[r for r, _ in SHIPPED])
def test_shipped_recipes_run_unchanged_within_their_budgets(tmp_path, recipe, mode):
    # the first 400 s hold every recipe's hardest heating (later cycles repeat it from cold)
    duration = min(load_recipe(CONFIGS / recipe, mode=mode).recipe.duration_s, 400.0)
    res, _ = _run(tmp_path, recipe, mode, duration=duration)
    assert "heat_budget" not in res.reason, res.reason
    assert res.status == "success", res.reason
    for w, hb in res.summary["heat_budget"].items():
        assert hb["peak_estimate_c"] < LIMIT_C, (w, hb)


def test_validate_warns_with_the_estimated_peak(capsys):
    from smarig.cli import main

    rc = main(["validate", str(CONFIGS / "binary.yaml"), "--set", "controller.heat_s=14"])
    out = capsys.readouterr().out
    assert rc == 0
    line = next(ln for ln in out.splitlines() if "heat budget" in ln)
    peak = float(line.split("estimated peak ", 1)[1].split(" °C", 1)[0])
    stop = float(line.split("at about t = ", 1)[1].split(" s", 1)[0])
    assert peak > LIMIT_C and 5.0 < stop < 5.0 + 14.0  # heating starts at 5 s
    assert main(["validate", str(CONFIGS / "binary.yaml")]) == 0
    assert "heat budget" not in capsys.readouterr().out  # the thesis pulse: no warning


def test_disabling_the_budget_is_explicit_warned_and_logged(tmp_path, capsys):
    from smarig.cli import main
    from smarig.record import read_run

    out = tmp_path / "off"
    rc = main(["run", "binary", "--port", "sim://", "--recipe", str(CONFIGS / "binary.yaml"),
               "--out", str(out), "--quiet", "--duration", "20",
               "--set", "rig.heat_budget.disable=true"])
    err = capsys.readouterr().err
    assert rc == 0
    assert "heat_budget.disable is true" in err  # recipe warning before the run
    assert "the heat budget of sma1 is disabled" in err  # and at start
    run = read_run(out)
    assert run.events[0]["kind"] == "heat_budget_disabled"
    assert run.summary["heat_budget"]["sma1"] == {"disabled": True}
