"""Re-measure the constants that were measured on the simulated plant, after it changes.

    PYTHONPATH=src:tests/control python benchmarks/rederive_plant_constants.py [--holds] [--out DIR]

1. Phase resistances (configs/phase_resistances.yaml): binary runs of each wire on
   sim:// at 3..6 s, `smarig identify`'s code on each, the shortest pulse identify
   accepts whose stroke is within 2 % of the largest accepted (tests/control/sim_runs.py,
   the procedure the closed-loop tests use).
2. With --holds, PRFC's first balance duties: 60 s holds of each wire (PRFC, one cycle,
   75 s dwell, the wire first) at a range of first duties, and the lowest duty whose 60 s
   displacement drift is within 0.005 mm (one ADC count of the laser) of the smallest
   drift among the candidates (docs/prfc.md). configs/prfc.yaml no longer types them:
   its hold.first_duty_per_wire is the rig fragment's hold_duty (smarig commission,
   bash scripts/commission-sim.sh); this is a cross-check of those.

Prints what to write; changes no file.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "control"))

from sim_runs import CONFIGS, identify_wires, phase_override, run  # noqa: E402


def first_hold_drift(
    run_data, wire: str, r_ms: float, window_s: float = 60.0
) -> tuple[float, float]:
    t = run_data.t
    st = np.asarray(run_data.col(f"{wire}_state"))
    ref = np.asarray(run_data.col(f"{wire}_r_ref_ohm"), dtype=float)
    held = np.nonzero(st == "holding")[0]
    first = held[: np.argmax(np.diff(np.r_[held, held[-1] + 2]) > 1) + 1]
    at = first[np.isclose(ref[first], ref[first[-1]])]
    t0 = t[at[0]]
    m = (t >= t0) & (t <= t0 + window_s)
    e = np.asarray(run_data.col(f"{wire}_r_ohm"))[m] - r_ms
    d = np.asarray(run_data.col("disp_mm"))[m]
    return float(1e3 * np.sqrt(np.mean(e**2))), float(d.max() - d.min())


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--holds", action="store_true")
    ap.add_argument(
        "--duties", default="", help="per wire candidate duties, e.g. sma1=20,22,24;sma2=10,12"
    )
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    tmp = Path(args.out or tempfile.mkdtemp(prefix="rederive_"))
    ident = identify_wires(tmp)
    print("phase resistances (configs/phase_resistances.yaml):")
    for w, (hs, _, p) in ident.items():
        print(
            f"  {w}: heat {hs} s  r_mf {p.r_mf_ohm:.5f} r_as {p.r_as_ohm:.5f} r_af {p.r_af_ohm:.5f} "
            f"r_ms {p.r_ms_ohm:.5f} stroke {p.stroke_mm:.4f}"
        )
    if not args.holds:
        return 0
    ov = phase_override(ident)
    cands = {"sma1": [16, 18, 20, 22, 24, 26], "sma2": [8, 10, 12, 14, 16, 18]}
    for part in filter(None, args.duties.split(";")):
        w, vals = part.split("=")
        cands[w] = [float(v) for v in vals.split(",")]
    chosen = {}
    for first, second in (("sma1", "sma2"), ("sma2", "sma1")):
        res = []
        for duty in cands[first]:
            r = run(
                CONFIGS / "prfc.yaml",
                tmp / f"hold_{first}_{duty}",
                [
                    ov,
                    "controller.cycles=1",
                    "controller.dwell_s=75",
                    f"controller.order=[{first}, {second}]",
                    "controller.hold.first_duty_per_wire="
                    + json.dumps({first: duty, second: cands[second][len(cands[second]) // 2]}),
                ],
            )
            rms, drift = first_hold_drift(r, first, ident[first][2].r_ms_ohm)
            res.append((duty, rms, drift))
            print(
                f"  {first} first duty {duty:5.1f}: 60 s drift {drift:.3f} mm, RMS from R_ms {rms:.2f} mOhm",
                flush=True,
            )
        best = min(dr for _, _, dr in res)
        chosen[first] = min(d for d, _, dr in res if dr <= best + 0.005)
    print("first_duty_per_wire:", chosen)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
