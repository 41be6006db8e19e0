"""The fitted preset file (read back by the plant's loader), its provenance, the report and the CLI."""

from __future__ import annotations

import json
from dataclasses import fields

import pytest

from smarig.cli import main
from smarig.fit import fit, load_run, read_provenance, text_report, write_preset
from smarig.plant import Rig, WireParams, load_preset_file, preset, rig_preset

FEW = ["h0_w_m2k", "as_c", "stroke_m"]


@pytest.fixture(scope="module")
def small_fit(binary_run):
    d = load_run(binary_run(5.0))
    return d, fit([d], preset("sma1", h0_w_m2k=52.0, as_c=63.0), FEW, n_starts=1)


def test_preset_file_round_trip(small_fit, tmp_path):
    data, res = small_fit
    path = write_preset(res, tmp_path / "mywire.yaml", base_name="sma1")
    wire = load_preset_file(path)
    assert wire.name == "mywire"
    for f in fields(WireParams):
        if f.name != "name":
            assert getattr(wire, f.name) == getattr(res.wire, f.name), f.name
    prov = read_provenance(path)
    assert prov["base"] == "sma1" and prov["smarig_version"]
    assert [r["path"] for r in prov["runs"]] == [data.source]
    assert set(prov["free"]) == set(FEW)
    assert all(prov["free"][n]["sigma"] > 0 for n in FEW)
    # the simulated rig runs the file's wire
    rig = Rig([wire], rig_preset("sma1"), noise=False)
    for _ in range(200):
        rig.step(0.05, [1.0])
    assert rig.displacement_mm > 0.3


def test_text_report_lists_every_free_parameter(small_fit):
    _, res = small_fit
    txt = text_report(res)
    for n in FEW:
        assert n in txt
    assert "RMS displacement" in txt


def test_cli_writes_preset_report_and_figure(binary_run, tmp_path, capsys):
    out = tmp_path / "w.yaml"
    code = main(
        [
            "fit",
            str(binary_run(5.0)),
            "--out",
            str(out),
            "--free",
            "h0_w_m2k,as_c",
            "--starts",
            "1",
            "--json",
        ]
    )
    assert code == 0
    prov = json.loads(capsys.readouterr().out)
    assert prov["out"] == str(out) and set(prov["free"]) == {"h0_w_m2k", "as_c"}
    assert (tmp_path / "w.report.txt").exists()
    assert (tmp_path / "w.report.png").stat().st_size > 10_000
    assert load_preset_file(out).as_c == pytest.approx(prov["free"]["as_c"]["value"])


@pytest.mark.parametrize(
    "extra, says",
    [
        (["--free", "bogus"], "--free: free parameter 'bogus'"),
        (["--free=-h0_w_m2k,-bogus"], "'bogus'"),
        (["--free", "ms_poly[9]"], "index out of range"),
        (["--free", ","], "at least one free parameter"),
        (["--base", "nope"], "--base: expected a preset name"),
        (["--base", "{tmp}/missing.yaml"], "missing.yaml"),
        (["--base", "{tmp}/bad.yaml"], "--base: {tmp}/bad.yaml: as_c: expected a number"),
    ],
)
def test_cli_usage_errors_exit_2_before_any_run_is_read(extra, says, tmp_path, capsys):
    """A bad --free or --base is usage (exit 2, docs/cli.md), named, and found before the
    runs are read: the run directory here does not even exist."""
    (tmp_path / "bad.yaml").write_text("as_c: warm\n", encoding="utf-8")
    extra = [e.replace("{tmp}", str(tmp_path)) for e in extra]
    out = tmp_path / "w.yaml"
    code = main(["fit", str(tmp_path / "no-such-run"), "--base", "sma1", "--out", str(out),
                 *extra])
    assert code == 2
    assert says.replace("{tmp}", str(tmp_path)) in capsys.readouterr().err
    assert not out.exists()


def test_cli_a_run_that_is_not_there_is_the_analysis_that_cannot_be_done(tmp_path, capsys):
    code = main(["fit", str(tmp_path / "no-such-run"), "--out", str(tmp_path / "w.yaml")])
    assert code == 4
    assert "no-such-run" in capsys.readouterr().err
