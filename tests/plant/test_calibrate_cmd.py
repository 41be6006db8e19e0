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


def test_a_variant_is_checked_and_changes_the_model_only_inside_its_block():
    from smarig.errors import PlantError
    from smarig.plant import calibrate as C

    fixed, bounds = C.parse_variant(["end_contact_w_k=0.002", "n_nodes=16"],
                                    ["alpha_a_per_k=5e-6:11e-6"])
    assert fixed == {"end_contact_w_k": 0.002, "n_nodes": 16} and isinstance(fixed["n_nodes"], int)
    assert bounds == {"alpha_a_per_k": (5e-6, 11e-6)}
    before = (dict(C.FIXED), list(C.SHARED), list(C.PER_WIRE))
    with C.variant(fixed, bounds):
        assert C.FIXED["end_contact_w_k"] == 0.002 and C.FIXED["n_nodes"] == 16
        row = next(r for r in C.SHARED if r[0] == "alpha_a_per_k")
        assert row[1:3] == (5e-6, 11e-6) and 5e-6 <= row[3] <= 11e-6  # start moved inside
        lo, hi, x0 = C.bounds()
        assert np.all(lo <= x0) and np.all(x0 <= hi)
    assert (dict(C.FIXED), list(C.SHARED), list(C.PER_WIRE)) == before
    for fix, bound, msg in (
        (["zz=1"], [], "KEY one of n_nodes"),
        (["end_contact_w_k=x"], [], "not a number"),
        (["end_contact_w_k=nan"], [], "finite"),
        ([], ["d_af=9"], "two numbers LO:HI"),
        ([], ["d_af=9:3"], "LO < HI"),
        ([], ["zz=1:2"], "NAME one of h0_w_m2k"),
    ):
        with pytest.raises(PlantError, match=msg):
            C.parse_variant(fix, bound)
    # a variant never lands over the shipped presets or the docs' tables
    with pytest.raises(PlantError, match="--out-dir"):
        C.run(fix=["end_contact_w_k=0.002"], loo=False)
    with pytest.raises(PlantError, match="--docs"):
        C.run(bound=["d_af=5:40"], docs="docs/simulator.md", write=False, loo=False)


def test_a_bound_on_a_fixed_constant_fits_it_and_only_inside_the_block():
    """``--bound latent_heat_j_kg=12e3:25e3`` frees a constant the fit holds fixed: it
    leaves FIXED, is fitted as the last shared constant (starting from the presets'
    value), reaches the wires and the constants table, and is fixed again afterwards."""
    from smarig.errors import PlantError
    from smarig.plant import calibrate as C
    from smarig.plant.params import PRESETS

    fixed, bounds = C.parse_variant([], ["latent_heat_j_kg=12000:25000"])
    before = (dict(C.FIXED), list(C.SHARED), list(C.PER_WIRE))
    figs, doc = C.load_figures()
    corners = {w: doc["corners"][w] for w in C.WIRES}
    base = {w: PRESETS[f"{w}_nodes"] for w in C.WIRES}
    with C.variant(fixed, bounds):
        assert "latent_heat_j_kg" not in C.FIXED
        assert C.SHARED[-1] == ("latent_heat_j_kg", 12000.0, 25000.0, 24200.0)
        lo, hi, x0 = C.bounds()
        x = C._x_of(base, corners)
        assert len(x) == len(x0) and np.all(lo <= x) and np.all(x <= hi)
        x[len(C.SHARED) - 1] = 16000.0
        ws = C.wires_from_x(x, base, corners)
        assert ws["sma1"].latent_heat_j_kg == ws["sma2"].latent_heat_j_kg == 16000.0
        assert "latent_heat_j_kg (freed by --bound) | 1.6e+04 | 12000-25000" in \
            C.constants_table(ws, corners)
    assert (dict(C.FIXED), list(C.SHARED), list(C.PER_WIRE)) == before
    with pytest.raises(PlantError, match="also given to --fix"):
        C.parse_variant(["latent_heat_j_kg=16000"], ["latent_heat_j_kg=12000:25000"])
    with pytest.raises(PlantError, match="NAME one of"):
        C.parse_variant([], ["n_nodes=8:16"])  # the mesh is structure, never fitted


def test_variant_arguments_are_usage_errors_on_the_cli(capsys):
    assert main(["calibrate-presets", "--fix", "zz=1", "--dry-run"]) == 2
    assert "error: --fix zz=1: expected KEY=VALUE" in capsys.readouterr().err
    assert main(["calibrate-presets", "--fix", "end_contact_w_k=0.01"]) == 2
    assert "--out-dir" in capsys.readouterr().err


@pytest.mark.slow
def test_a_variant_is_fitted_into_its_own_directory(tmp_path):
    from smarig.plant import calibrate as C
    from smarig.plant.params import _PRESET_DIR, load_preset_file

    shipped = {n: (_PRESET_DIR / f"{n}.yaml").read_bytes() for n in ("sma1_nodes", "sma2_nodes")}
    lines: list[str] = []
    assert C.run(loo=False, max_nfev=2, fix=["end_contact_w_k=0.002"],
                 bound=["alpha_a_per_k=5e-6:11e-6"], out_dir=tmp_path, log=lines.append) == 0
    for n in ("sma1_nodes", "sma2_nodes"):
        w = load_preset_file(tmp_path / f"{n}.yaml")
        assert w.end_contact_w_k == 0.002 and 5e-6 <= w.alpha_a_per_k <= 11e-6
        assert (_PRESET_DIR / f"{n}.yaml").read_bytes() == shipped[n]  # untouched
    assert any("end_contact_w_k 0.002" in s for s in lines)  # its constants table says so
    assert C.FIXED["end_contact_w_k"] == 0.2
