"""smarig calibrate-presets: its data file, its leave-one-out and the presets it wrote."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from smarig.cli import main
from smarig.plant import PRESETS
from smarig.plant.calibrate import ch6_from_table, linear_loo, load_figures


def test_every_figure_names_its_source_and_use():
    figs, doc = load_figures()
    assert len({f.id for f in figs}) == len(figs)
    assert {f.use for f in figs} == {"calibration", "check"}
    for f in figs:
        assert f.source and f.tol > 0 and f.wire in ("sma1", "sma2")
    assert set(doc["corners"]) >= {"sma1", "sma2", "source"}


def test_linear_leave_one_out_equals_refitting_a_linear_model_without_the_row():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(12, 3))
    y = a @ np.array([1.0, -2.0, 0.5]) + rng.normal(scale=0.1, size=12)
    x = np.linalg.lstsq(a, y, rcond=None)[0]
    sol = SimpleNamespace(jac=a, fun=a @ x - y, active_mask=np.zeros(3))
    loo = linear_loo(sol)
    for i in range(12):
        keep = np.arange(12) != i
        xi = np.linalg.lstsq(a[keep], y[keep], rcond=None)[0]
        assert loo[i] == pytest.approx(a[i] @ xi - y[i], rel=1e-9)


def test_ch6_preset_is_the_chapter_table():
    _, doc = load_figures()
    w = ch6_from_table(doc)
    p = PRESETS["ch6"]
    for key in ("as_c", "af_c", "ms_c", "mf_c", "q_c", "e_c", "h0_w_m2k", "stroke_m"):
        assert getattr(p, key) == pytest.approx(getattr(w, key), rel=1e-12), key
    assert np.allclose(p.increase_j, w.increase_j) and np.allclose(p.increase_nt, w.increase_nt)


def test_presets_were_written_by_the_command():
    from smarig.plant.params import _PRESET_DIR

    for name in ("sma1_nodes", "sma2_nodes", "ch6"):
        head = (_PRESET_DIR / f"{name}.yaml").read_text().splitlines()[0]
        assert "calibrate-presets" in head


def test_the_command_is_on_the_cli(capsys):
    with pytest.raises(SystemExit) as e:
        main(["calibrate-presets", "--help"])
    assert e.value.code == 0
    assert "--no-loo" in capsys.readouterr().out
