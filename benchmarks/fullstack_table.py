"""The thesis's binary tables through the full stack: ``smarig run`` on sim:// then ``smarig analyze``.

    PYTHONPATH=src python benchmarks/fullstack_table.py

Runs on the thesis bench (``sim://?wires=sma1,sma2&ambient=24``: both wires
in series, one heated) and prints a Markdown table of the analysis figures
beside the thesis's values (chapter 3). docs/analysis.md quotes it.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import tempfile
from pathlib import Path

from smarig.cli import main

ROOT = Path(__file__).resolve().parents[1]
RECIPE = str(ROOT / "configs" / "binary.yaml")
TWO = "rig.wires=[{name: sma1, preset: sma1}, {name: sma2, preset: sma2}]"
THESIS = {
    ("sma1", 4): "7.6 s / 0.75 mm", ("sma1", 5): "13 s / 0.84 mm", ("sma1", 6): "16 s / 0.9 mm",
    ("sma1", 7): "17 s / 0.9 mm", ("sma1", 8): "18.5 s / 0.9 mm", ("sma1", 9): "18.6 s / 0.9 mm",
    ("sma1", 10): "20 s / 0.9 mm", ("sma2", 3): "14 s / 0.71 mm",
}


def figures(tmp: Path, wire: str, heat_s: float) -> dict:
    out = tmp / f"{wire}-{heat_s:g}"
    args = ["run", "binary", "--port", "sim://?wires=sma1,sma2&ambient=24", "--recipe", RECIPE,
            "--out", str(out), "--quiet", "--duration", "150", "--set", TWO,
            "--set", f"controller.wires=[{wire}]", "--set", f"controller.heat_s={heat_s}",
            # the thesis's heating-time study overheats SMA1 on purpose (up to 10 s)
            "--set", "rig.heat_budget.max_temp_c=200"]
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(args) == 0
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["analyze", str(out), "--json"]) == 0
    return json.loads(buf.getvalue())["cycles"][0]


def main_table() -> None:
    keys = ("T_ab_s", "T_bc_s", "T_cd_s", "T_df_s", "cycle_s", "max_disp_mm")
    print("| wire | heating | T_ab (s) | T_bc (s) | T_cd (s) | T_df (s) | cycle (s) | max (mm) | thesis T_cd / max |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for (wire, hs), thesis in THESIS.items():
            c = figures(Path(tmp), wire, hs)
            cells = " | ".join(f"{c[k]:.3f}" if k == "max_disp_mm" else f"{c[k]:.2f}" for k in keys)
            print(f"| {wire} | {hs} s | {cells} | {thesis} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main_table()
