"""The HTML report's content: summary, one number format per quantity, mean
rows, the phase resistances a closed-loop run used, a report for a run without frames.
The same reports viewed in Chromium: test_report_browser.py."""

from __future__ import annotations

import re

import pytest
from reportruns import make_runs

from smarig.record import read_run
from smarig.report import build_report

pytestmark = pytest.mark.slow  # three simulated runs, their figures (and Chromium)


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    runs = make_runs(tmp_path_factory.mktemp("report-runs"))
    return {k: build_report(read_run(p)) for k, p in runs.items()}


def _table(html: str, cls: str) -> list[list[str]]:
    m = re.search(rf"<table class='{cls}'>(.*?)</table>", html, re.S)
    assert m, cls
    return [re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", row) for row in m.group(1).split("<tr")[1:]]


def test_cycle_table_formats_and_means(reports):
    rows = _table(reports["prfc"], "cycles")
    head = [re.sub(r"<.*", "", h) for h in rows[0]]
    assert head[:3] == ["wire", "heat on", "heat off"] and len(head) == 15
    body = rows[1:]
    assert [r[0] for r in body[-3:]] == ["mean sma1 (2)", "mean sma2 (2)", "mean, all (4)"]
    cols = {h: i for i, h in enumerate(head)}
    for r in body:
        for name in ("T_ab", "cycle", "energy"):
            assert re.fullmatch(r"-?\d+\.\d\d", r[cols[name]]), (name, r)
        assert re.fullmatch(r"-?\d+\.\d{3}", r[cols["max disp"]]), r
    for r in body[:-3]:
        assert re.fullmatch(r"\d+\.\d\d", r[cols["heat on"]])  # 2.00, never "2"
    # the mean row is the mean of the rows above it
    sma1 = [float(r[cols["cycle"]]) for r in body[:-3] if r[0] == "sma1"]
    assert float(body[-3][cols["cycle"]]) == pytest.approx(sum(sma1) / len(sma1), abs=0.006)


def test_summary_is_the_headline(reports):
    assert re.search(
        r"<h2 id='summary'>Summary</h2><ul class='headline'><li>sma1: 2 cycles, "
        r"mean cycle \d+\.\d s",
        reports["prfc"],
    )
    assert re.search(r"<li>tracking: RMSE \d\.\d{3} mm", reports["prdfc"])


def test_closed_loop_run_shows_the_phase_resistances_it_used(reports):
    html = reports["prfc"]
    assert "Phase resistances used by the run" in html
    assert "include rigs/sim-sma.yaml" in html  # configs/prfc.yaml's rig fragment
    rows = _table(html, "phase")
    assert [r[0] for r in rows[1:]] == ["sma1", "sma2"]
    assert all(re.fullmatch(r"1\.\d{4}", v) for r in rows[1:] for v in r[1:5])
    assert "class='note'" not in html.split("Phase resistances used")[1].split("Figures")[0]


def test_binary_run_identifies_its_phase_resistances(reports):
    rows = _table(reports["binary"], "phase")
    assert rows[1][0] == "sma1" and 1.4 < float(rows[1][4]) < 1.6


def test_tracking_run_has_no_cycle_table(reports):
    html = reports["prdfc"]
    assert "class='cycles'" not in html and "<h2 id='tracking'>Tracking</h2>" in html
    assert "not binary cycles: not tabled" in html


def test_run_that_failed_before_its_first_frame_gets_a_report(reports):
    html = reports["failed"]
    assert "recorded 0 frame(s)" in html and "no hello from the device" in html
    assert "<h2>Run</h2>" in html and "Recipe as run" in html and "<img" not in html
