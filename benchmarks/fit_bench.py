"""Fit benchmark: one wire fitted to a 1000 s chapter 6 profile run (target: under 60 s on two cores).

    PYTHONPATH=src python3 benchmarks/fit_bench.py [--starts 2] [--workers 2] [--json]

The run is synthetic (:func:`smarig.fit.synth.synth_run`: the ch6 preset under
the decaying triangles of configs/profile_ch6.yaml, sensor noise on, 19 700
frames). The fit starts from ch6 with h0 10 % low, the transformation
temperatures 1-2 K off and the stroke 5 % short, and frees the default set
(docs/fitting.md). Reported: wall time of :func:`smarig.fit.fit` alone, residual
evaluations, the displacement RMS, and each recovered parameter against the truth.
The machine's load average is printed too: other jobs on the two cores slow the
fit in proportion.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from smarig.fit import fit, load_run  # noqa: E402
from smarig.fit.space import get_value  # noqa: E402
from smarig.fit.synth import synth_run, triangles_duration_s, triangles_duty  # noqa: E402
from smarig.plant import preset, rig_preset  # noqa: E402

PEAKS = (2.35, 2.174, 1.998, 1.822, 1.646, 1.47)
SLOPE = 0.0235
TARGET_S = 60.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=2, help="optimiser starts (CLI default 2)")
    ap.add_argument("--workers", type=int, default=None, help="processes (default: fit's choice)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    truth = preset("ch6")
    base = preset(
        "ch6",
        h0_w_m2k=148.5,
        as_c=52.0,
        af_c=78.0,
        ms_c=29.0,
        mf_c=23.0,
        stroke_m=truth.stroke_m * 0.95,
    )
    with tempfile.TemporaryDirectory() as tmp:
        dur = triangles_duration_s(PEAKS, SLOPE) + 15.0
        path = synth_run(
            Path(tmp) / "run",
            truth,
            rig_preset("ch6"),
            triangles_duty(PEAKS, SLOPE),
            dur,
            seed=3,
            preset_name="ch6",
            mode="profile",
        )
        data = load_run(path)
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        res = fit([data], base, n_starts=args.starts, workers=args.workers)
        elapsed = time.perf_counter() - t0
    out = {
        "duration_s": round(data.duration_s, 1),
        "frames": data.n,
        "elapsed_s": round(elapsed, 2),
        "target_s": TARGET_S,
        "within_target": elapsed < TARGET_S,
        "nfev": res.nfev,
        "starts": args.starts,
        "rms_disp_mm": round(res.runs[0].rms_disp_mm, 5),
        "noise_disp_mm": round(res.runs[0].sigma_disp_mm, 5),
        "load_average_1min": round(load0, 2),
        "cpus": os.cpu_count(),
        "params": {
            e.name: {
                "fit": e.value,
                "sigma": e.sigma,
                "truth": get_value(truth, e.name),
                "status": "fixed" if e.fixed else ("ok" if e.determined else "undetermined"),
            }
            for e in res.estimates
        },
    }
    if args.json:
        print(json.dumps(out, indent=2, default=str))
    else:
        print(
            f"fit of a {out['duration_s']} s profile run ({data.n} frames): {elapsed:.1f} s "
            f"({'within' if out['within_target'] else 'OVER'} the {TARGET_S:.0f} s target), "
            f"{res.nfev} evaluations, {args.starts} start(s), load average {load0:.2f} "
            f"on {os.cpu_count()} CPUs"
        )
        print(
            f"RMS displacement {res.runs[0].rms_disp_mm * 1e3:.2f} µm "
            f"(noise {res.runs[0].sigma_disp_mm * 1e3:.2f} µm)"
        )
        for n, p in out["params"].items():
            print(f"  {n:<18} fit {p['fit']:<12.6g} truth {p['truth']:<12.6g} {p['status']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
