"""End to end on the simulated rig: record on sim://, fit, run the fitted file on sim://."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from smarig.analysis.cycle import cycle_figures
from smarig.cli import main
from smarig.fit import fit, load_run, replay, write_preset
from smarig.plant import preset

RECIPE = Path(__file__).resolve().parents[2] / "configs" / "binary.yaml"


def record(out: Path, heat_s: float, port: str = "sim://") -> Path:
    code = main(
        [
            "run",
            "binary",
            "--port",
            port,
            "--recipe",
            str(RECIPE),
            "--out",
            str(out),
            "--set",
            "duration_s=150",
            "--set",
            f"controller.heat_s={heat_s:g}",
            "--set",  # 7 s overheats SMA1 on purpose: explicit heat-budget override
            "rig.heat_budget.max_temp_c=200",
        ]
    )
    assert code == 0
    return out


@pytest.mark.slow
def test_sim_run_replays_at_noise_level_and_fitted_file_runs_on_sim(tmp_path):
    run5 = load_run(record(tmp_path / "r5", 5.0))
    assert run5.settle_s == 90.0  # the sim's default pre-run settle, from the port URL
    rp = replay(preset("sma1"), run5)
    resid = rp.disp_mm - run5.disp_mm
    assert np.sqrt(np.mean((resid - resid.mean()) ** 2)) < 2.5 * run5.sigma_disp_mm

    names = ["h0_w_m2k", "as_c", "af_c", "stroke_m"]
    res = fit(
        [run5],
        preset("sma1", h0_w_m2k=52.0, as_c=63.0, af_c=78.0, stroke_m=0.8e-3),
        names,
        n_starts=1,
    )
    path = write_preset(res, tmp_path / "fitted.yaml", base_name="sma1")
    truth7 = load_run(record(tmp_path / "t7", 7.0))
    fit7 = load_run(record(tmp_path / "f7", 7.0, port=f"sim://?wires=file:{path}"))
    assert np.sqrt(np.mean((fit7.disp_mm - truth7.disp_mm) ** 2)) < 0.03
    a = cycle_figures(truth7.t_s, truth7.disp_mm, 5.0, 12.0)
    b = cycle_figures(fit7.t_s, fit7.disp_mm, 5.0, 12.0)
    assert b.T_cd_s == pytest.approx(a.T_cd_s, rel=0.15)
