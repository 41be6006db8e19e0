"""Fit benchmark: one wire fitted to a 1000 s chapter 6 profile run (target: under 60 s on two cores).

    PYTHONPATH=src python3 benchmarks/fit_bench.py [--full] [--starts 2] [--workers 2]
        [--free-also 'increase_drop_k[*]'] [--json]

The run is synthetic (:func:`smarig.fit.synth.synth_run`, sensor noise on, the
ch6 preset, 20 Hz frames) and, as configs/profile_ch6.yaml, has the measurement
pulse off. Its input:

- default, the issue's "1000 s profile run": the first 1000 s of the recipe
  (its slope, 5.88e-3 V/s: the 2.35 V triangle and the 2.174 V one's rise to
  about 1.15 V; 20 000 frames). The digest's slope and its "about 1000 s"
  cannot both hold; at 4 x the slope the six triangles do fit in 1000 s, but
  the wire is then still half austenite (25 °C) at every trough, no loop
  closes, and the fit was measured to stop at 9.8 µm RMS (noise 1.4 µm) with
  MS_s 9 K off, in 61 s: docs/fitting.md;
- ``--full``: configs/profile_ch6.yaml itself (5.88e-3 V/s, 3910 s, 78 000 frames).

The fit starts from ch6 with every default-free parameter off the truth (h0
-9 %, transformation temperatures 1-2 K, stroke -5 %, MS_s / MS_f, the
increase-stage table, q; tests/fit/fitcases.py ``ch6_base``; the increase
drops T_i - T_ii 1 K off too) and frees the default set (docs/fitting.md),
plus ``--free-also``. Reported: wall time of :func:`smarig.fit.fit`
alone, residual evaluations, the displacement RMS, and each parameter against
the truth. The machine's load average is printed too: other jobs on the two
cores slow the fit in proportion.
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

from smarig.fit import default_free, fit, load_run  # noqa: E402
from smarig.fit.data import DEFAULT_PULSE_US  # noqa: E402
from smarig.fit.space import get_value  # noqa: E402
from smarig.fit.synth import synth_run, triangles_duty  # noqa: E402
from smarig.plant import preset, rig_preset  # noqa: E402

RECIPE = Path(__file__).resolve().parents[1] / "configs" / "profile_ch6.yaml"
TARGET_S = 60.0
DURATION_S = 1000.0


def recipe_profile() -> tuple[tuple[float, ...], float, float, float, bool]:
    """(peaks V, slope V/s, start s, duration s, pulse) of configs/profile_ch6.yaml."""
    import yaml

    r = yaml.safe_load(RECIPE.read_text())
    seg = r["controller"]["segments"][0]
    return (
        tuple(float(p) for p in seg["peaks"]),
        float(seg["slope_per_s"]),
        float(r["controller"]["start_s"]),
        float(r["duration_s"]),
        bool(r["rig"].get("pulse", True)),
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the full recipe run (3910 s)")
    ap.add_argument("--starts", type=int, default=2, help="optimiser starts (CLI default 2)")
    ap.add_argument(
        "--free-also",
        default="",
        help="comma-separated parameters freed besides the default set, e.g. 'increase_drop_k[*]'",
    )
    ap.add_argument("--workers", type=int, default=None, help="processes (default: fit's choice)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    truth = preset("ch6")
    q = -26.0
    base = preset(
        "ch6",
        h0_w_m2k=150.0,
        as_c=52.0,
        af_c=78.0,
        ms_c=29.0,
        mf_c=23.0,
        q_c=q,
        e_c=29.0 - q,
        ms_s_c=49.0,
        ms_f_c=30.0,
        increase_j=(0.0, 0.1, 0.25, 0.15, 0.0),
        increase_drop_k=(0.0, 2.9, 8.4, 7.3, 0.0),  # T_i - T_ii, 1 K off (fixed by default)
        stroke_m=truth.stroke_m * 0.95,
    )
    free = default_free(base) + [n for n in args.free_also.split(",") if n.strip()]
    peaks, slope, start, dur, pulse = recipe_profile()
    if not args.full:
        dur = DURATION_S  # the recipe's first 1000 s
    with tempfile.TemporaryDirectory() as tmp:
        path = synth_run(
            Path(tmp) / "run",
            truth,
            rig_preset("ch6"),
            triangles_duty(peaks, slope, start_s=start),
            dur,
            seed=3,
            pulse_us=DEFAULT_PULSE_US if pulse else 0.0,
            preset_name="ch6",
            mode="profile",
        )
        data = load_run(path)
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        res = fit([data], base, free, n_starts=args.starts, workers=args.workers)
        elapsed = time.perf_counter() - t0
    out = {
        "profile": "configs/profile_ch6.yaml" if args.full else "its first 1000 s",
        "slope_v_s": round(slope, 6),
        "pulse": pulse,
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
            f"fit of a {out['duration_s']} s profile run ({out['profile']}, {slope:.5g} V/s, "
            f"pulse {'on' if pulse else 'off'}, {data.n} frames): {elapsed:.1f} s "
            f"({'within' if out['within_target'] else 'OVER'} the {TARGET_S:.0f} s target), "
            f"{res.nfev} evaluations, {args.starts} start(s), load average {load0:.2f} "
            f"on {os.cpu_count()} CPUs"
        )
        print(
            f"RMS displacement {res.runs[0].rms_disp_mm * 1e3:.2f} µm "
            f"(noise {res.runs[0].sigma_disp_mm * 1e3:.2f} µm)"
        )
        for n, p in out["params"].items():
            print(
                f"  {n:<18} fit {p['fit']:<12.6g} +- {p['sigma']:<10.3g} "
                f"truth {p['truth']:<12.6g} {p['status']}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
