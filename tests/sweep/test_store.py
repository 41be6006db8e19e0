"""The sweep directory: streamed tables, resumption after Ctrl-C, refusal of another sweep.

The coordinator is driven with a cheap executor (records made up from the point's
values, in the form execute_point returns), so these tests run no simulation;
tests/sweep/test_sweep_sim.py runs real points.
"""

from __future__ import annotations

import pytest

from _shared import ROOT
from smarig.parallel import Backend
from smarig.sweep import SweepDir, SweepError, build_spec, read_table, run_sweep
from smarig.sweep.store import table_columns

RECIPE = ROOT / "configs" / "prfc.yaml"


def fake_record(task):
    amb, seed = task.values["ambient"], task.values["seed"]
    cycles = [{"wire": w, "heat_on_s": 10.0 * k, "cycle_s": 40.0 + amb / 10 + k + seed / 100,
               "T_cd_s": 2.0 + k, "energy_j": None} for w in ("sma1", "sma2") for k in range(2)]
    analyze = {"run": "", "mode": "prfc", "status": "success", "cycles": cycles,
               "skipped": [], "tracking": {}}
    return {"point": task.point, "values": dict(task.values), "path": "port", "mode": "prfc",
            "status": "success", "reason": "controller finished (done)", "frames": 100,
            "duration_s": 5.0, "analyze": analyze,
            "floors": [{"wire": w, "meets": amb < 24, "why": "" if amb < 24 else "slow",
                        "gain_pct": 30.0 - amb / 2} for w in ("sma1", "sma2")]}


def fake_batch(tasks):
    return [fake_record(t) for t in tasks]


def _spec(amb="18:30:2", seeds="1:3"):
    return build_spec([f"ambient={amb}"], [], ("sma1", "sma2"), seeds=seeds)


def _sorted_rows(path, cols=None):
    t = read_table(path, cols)
    names = list(t)
    rows = list(zip(*(t[c] for c in names), strict=True))
    return names, sorted(rows, key=lambda r: tuple("" if v is None else str(v) for v in r))


class _StopAfter:
    def __init__(self, n):
        self.n = n

    def __call__(self, rec, done, total):
        if done >= self.n:
            raise KeyboardInterrupt


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_ctrl_c_keeps_the_finished_points_and_a_resume_runs_only_the_rest(tmp_path, fmt):
    spec = _spec()
    out = tmp_path / "sw"
    r1 = run_sweep(out, RECIPE, "prfc", spec, Backend(), table_format=fmt,
                   on_record=_StopAfter(8), executor=fake_batch)
    assert r1.interrupted and r1.n_done == 8 and r1.n_points == 21
    sd = SweepDir(out)
    assert sd.done() == set(range(8))
    t = read_table(out / f"table.{fmt}")
    assert sorted(set(t["point"])) == list(range(8)) and len(t["point"]) == 8 * 4
    assert not list(out.glob("*.tmp"))  # the tables were put in place at Ctrl-C

    asked = []

    def counting(tasks):
        asked.extend(t.point for t in tasks)
        return fake_batch(tasks)

    r2 = run_sweep(out, RECIPE, "prfc", spec, Backend(), table_format=fmt, executor=counting)
    assert sorted(asked) == list(range(8, 21))
    assert not r2.interrupted and r2.n_done == 21 and r2.n_run == 13
    whole = run_sweep(tmp_path / "whole", RECIPE, "prfc", spec, Backend(), table_format=fmt,
                      executor=fake_batch)
    assert whole.n_done == 21
    for name in ("table", "robustness"):
        assert _sorted_rows(out / f"{name}.{fmt}") == _sorted_rows(tmp_path / "whole" /
                                                                   f"{name}.{fmt}")
    # a third run has nothing left to do
    r3 = run_sweep(out, RECIPE, "prfc", spec, Backend(), table_format=fmt, executor=counting)
    assert r3.n_run == 0 and r3.n_done == 21 and len(asked) == 13


def test_parquet_and_csv_tables_hold_the_same_cells(tmp_path):
    spec = _spec("20,24", "1")
    for fmt in ("parquet", "csv"):
        run_sweep(tmp_path / fmt, RECIPE, "prfc", spec, Backend(), table_format=fmt,
                  executor=fake_batch)
    cols = table_columns([k.name for k in spec.keys])
    p, c = read_table(tmp_path / "parquet" / "table.parquet"), read_table(tmp_path / "csv" /
                                                                          "table.csv")
    assert list(p) == list(c) == cols
    for col in cols:
        for a, b in zip(p[col], c[col], strict=True):
            assert a == b or (a == "" and b is None) or (isinstance(a, float) and a == float(b)), \
                (col, a, b)


def test_aborted_points_are_not_kept(tmp_path):
    def aborting(tasks):
        return [{**fake_record(t), "status": "aborted"} if t.point % 2 else fake_record(t)
                for t in tasks]

    r = run_sweep(tmp_path / "sw", RECIPE, "prfc", _spec("20,22,24", "1"), Backend(),
                  executor=aborting)
    assert r.interrupted and SweepDir(tmp_path / "sw").done() == {0, 2}


def test_another_sweep_in_the_same_directory_is_refused(tmp_path):
    run_sweep(tmp_path / "sw", RECIPE, "prfc", _spec("20,24", "1"), Backend(),
              executor=fake_batch)
    with pytest.raises(SweepError, match="holds another sweep"):
        run_sweep(tmp_path / "sw", RECIPE, "prfc", _spec("20,26", "1"), Backend(),
                  executor=fake_batch)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(SweepError, match="not a sweep directory"):
        run_sweep(tmp_path / "other", RECIPE, "prfc", _spec("20", "1"), Backend(),
                  executor=fake_batch)


def test_points_file_lists_every_point_in_id_order(tmp_path):
    spec = _spec("20,24", "1:2")
    run_sweep(tmp_path / "sw", RECIPE, "prfc", spec, Backend(), executor=fake_batch)
    pts = list(SweepDir(tmp_path / "sw").points())
    assert pts == [{"point": i, **p} for i, p in enumerate(spec.points())]


def test_robustness_report_says_where_the_floors_hold_and_why_not(tmp_path):
    from smarig.report.sweep import robustness, write_summary

    run_sweep(tmp_path / "sw", RECIPE, "prfc", _spec("20:26:2", "1:3"), Backend(),
              executor=fake_batch)
    rep = robustness(tmp_path / "sw")
    assert set(rep) == {"sma1", "sma2"}
    r = rep["sma1"]
    assert (r["points"], r["meets"]) == (12, 6)
    assert r["meets_ranges"]["ambient"] == (20, 22)
    assert r["fail_causes"] == {"slow": 6}
    assert [(c["ambient"], c["meets"], c["why"]) for c in r["grid"]] == [
        (20, "3/3", ""), (22, "3/3", ""), (24, "0/3", "slow 3"), (26, "0/3", "slow 3")]
    assert sorted(p["point"] for p in r["failing"]) == list(range(6, 12))
    html = write_summary(tmp_path / "sw").read_text()
    assert "sma1: meets its floors at 6 of 12 points" in html
    assert "<td>0/3</td><td>slow 3</td>" in html
