"""Through the full stack: the thesis's SMA1 latency table (chapter 3) from ``smarig run`` + ``analyze``.

5 V pulses of 4..10 s on sim:// (preset sma1, 24 °C). Tolerances are the
simulator's calibration targets (docs/simulator.md): T_cd within 25 % of the thesis and rising with the
heating time; maximum displacement within 0.05 mm for 5..10 s (the 4 s pulse's
0.66 mm against 0.75 mm is a calibration gap named in docs/analysis.md).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from smarig.cli import main

BINARY = Path(__file__).resolve().parents[2] / "configs" / "binary.yaml"
THESIS = {
    4: (7.6, 0.75),
    5: (13.0, 0.84),
    6: (16.0, 0.9),
    7: (17.0, 0.9),
    8: (18.5, 0.9),
    9: (18.6, 0.9),
    10: (20.0, 0.9),
}  # heating s: (T_cd s, max displacement mm)


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    base = tmp_path_factory.mktemp("latency")
    out = {}
    for hs in THESIS:
        d = base / f"sma1-{hs}"
        assert (
            main(
                [
                    "run",
                    "binary",
                    "--port",
                    "sim://?wires=sma1,sma2&ambient=24",  # the thesis bench: SMA2 idle in series
                    "--recipe",
                    str(BINARY),
                    "--out",
                    str(d),
                    "--quiet",
                    "--duration",
                    "150",
                    "--set",
                    f"controller.heat_s={hs}",
                    "--set",  # the study overheats on purpose (up to 10 s): explicit override
                    "rig.heat_budget.max_temp_c=200",
                ]
            )
            == 0
        )
        out[hs] = d
    return out


@pytest.mark.slow
def test_latency_rises_with_heating_time_as_in_the_thesis(table, capsys):
    t_cd = {}
    for hs, d in table.items():
        capsys.readouterr()
        assert main(["analyze", str(d), "--json"]) == 0
        (c,) = json.loads(capsys.readouterr().out)["cycles"]
        t_cd[hs] = c["T_cd_s"]
        assert c["T_cd_s"] == pytest.approx(THESIS[hs][0], rel=0.25), hs
        if hs >= 5:
            assert c["max_disp_mm"] == pytest.approx(THESIS[hs][1], abs=0.05), hs
    values = [t_cd[h] for h in sorted(t_cd)]
    assert all(b > a for a, b in zip(values, values[1:], strict=False))
