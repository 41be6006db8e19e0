"""Fit benchmark: one wire fitted to a 1000 s chapter 6 profile run (target: under 60 s on two cores).

    PYTHONPATH=src python3 benchmarks/fit_bench.py [--profile 1000s|short|full|nodes] [--starts 2]
        [--workers 2] [--free-also 'increase_drop_k[*]'] [--seed 3] [--loops] [--json]

The run is synthetic (:func:`smarig.fit.synth.synth_run`, sensor noise on, the
ch6 preset, 20 Hz frames) and, as configs/profile_ch6.yaml, has the measurement
pulse off. Its input:

- default, the 1000 s benchmark input of docs/fitting.md: the first 1000 s of the recipe
  (its slope, 5.88e-3 V/s: the 2.35 V triangle and the 2.174 V one's rise to
  about 1.15 V; 20 000 frames). The thesis's slope and its "about 1000 s"
  cannot both hold; at 4 x the slope the six triangles do fit in 1000 s, but
  the wire is then still half austenite (25 °C) at the first troughs and no
  loop closes: not the chapter's figure (docs/fitting.md: that fit reaches the
  noise but returns q_c 18 K off, with a warning since 2026-12-17). This 1000 s
  input holds no minor loop, so its minor-loop parameters come out "no effect"
  (1.04 s at load 1.8, 2026-12-18);
- ``--profile short``: three of the recipe's triangles (2.35, 1.822, 1.47 V) at its
  slope, 1930 s (the fast test's input, tests/fit/test_fit.py);
- ``--profile full``: configs/profile_ch6.yaml's six triangles (5.88e-3 V/s, 3910 s,
  78 000 frames; the recipe's inner reversals after them are not part of this input);
- ``--profile nodes``: the node wire ``sma1_nodes`` (measurement pulse on), 1000 s of
  binary cycles at 5 V (NODE_PULSES: 5, 3, 4, 6, 2.5 and 4.5 s of heating every 160 s,
  from 5 s), fitted from the base of tests/fit/test_node_fit.py (h0 +15 %, the
  transformation temperatures 2-3 K, stroke -5 %, the ends' heat capacity doubled,
  a spread of 3 K) with the default free set of a node base.

``--loops`` also prints the displacement-voltage loops of the recorded and the
fitted displacement (:func:`smarig.fit.loops.triangle_loops`): the numbers the
nested-loop tests assert.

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
from smarig.fit.synth import synth_run, triangles_duration_s, triangles_duty  # noqa: E402
from smarig.plant import preset, rig_preset  # noqa: E402

RECIPE = Path(__file__).resolve().parents[1] / "configs" / "profile_ch6.yaml"
NODE_PULSES = (5.0, 3.0, 4.0, 6.0, 2.5, 4.5)  # s of heating, one every NODE_PERIOD_S
NODE_PERIOD_S = 160.0
TARGET_S = 60.0
DURATION_S = 1000.0


def recipe_profile() -> tuple[tuple[float, ...], float, float, float, bool]:
    """(peaks V, slope V/s, start s, duration s, pulse) of configs/profile_ch6.yaml's triangles.

    The duration is the six triangles' (their first segment) plus 7 s at 0 V; the inner
    reversals that follow them in the recipe are left out.
    """
    import yaml

    r = yaml.safe_load(RECIPE.read_text())
    seg = r["controller"]["segments"][0]
    return (
        tuple(float(p) for p in seg["peaks"]),
        float(seg["slope_per_s"]),
        float(r["controller"]["start_s"]),
        triangles_duration_s(tuple(float(p) for p in seg["peaks"]), float(seg["slope_per_s"]),
                             float(r["controller"]["start_s"])) + 7.0,
        bool(r["rig"].get("pulse", True)),
    )


def _timed_fit(path, base, free, args):
    """The run at ``path`` loaded and fitted: (data, result, seconds of fit alone, load)."""
    data = load_run(path)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    res = fit([data], base, free, n_starts=args.starts, workers=args.workers)
    return data, res, time.perf_counter() - t0, load0


def _figures(data, res, elapsed: float, load0: float, starts: int, truth) -> dict:
    """The keys every profile reports: the run, the fit's time and cost, each parameter."""
    return {
        "duration_s": round(data.duration_s, 1),
        "frames": data.n,
        "elapsed_s": round(elapsed, 2),
        "target_s": TARGET_S,
        "within_target": elapsed < TARGET_S,
        "nfev": res.nfev,
        "starts": starts,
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


def print_loops(data, res) -> None:
    """The loop figures of the recorded and the fitted displacement (tests/fit/test_fit.py)."""
    import itertools

    import numpy as np

    from smarig.fit import replay
    from smarig.fit.loops import heating_spread, triangle_loops

    fit_d = replay(res.wire, data).disp_mm + res.runs[0].offset_mm
    rec = triangle_loops(data.t_s, data.duty_pwm, data.disp_mm)
    fit_l = triangle_loops(data.t_s, data.duty_pwm, fit_d)
    for name, loops in (("recorded", rec), ("fitted", fit_l)):
        floor = max(lp.d_start_mm for lp in loops) + 0.02
        spread = max(
            (heating_spread(a, b, floor) for a, b in itertools.combinations(loops, 2)),
            default=float("nan"),
        )
        print(
            f"{name}: heating branches within {spread * 1e3:.1f} µm of each other; "
            f"largest |end - start| {max(abs(lp.d_end_mm - lp.d_start_mm) for lp in loops) * 1e3:.1f} µm"
        )
        for lp in loops:
            print(
                f"  peak {lp.peak_v:.3f} V: start {lp.d_start_mm:.4f} end {lp.d_end_mm:.4f} "
                f"max {lp.d_max_mm:.4f} mm, increase {lp.increase_mm:.4f} mm, "
                f"cooling half-way at {lp.v_half_cooling_v:.3f} V"
            )
    for a, b in itertools.pairwise(fit_l):
        diff = [a.cooling[k] - b.cooling[k] for k in a.cooling if k in b.cooling]
        print(
            f"fitted cooling branches {a.peak_v:.3f} V over {b.peak_v:.3f} V: "
            f"{min(diff) * 1e3:+.2f} .. {max(diff) * 1e3:+.1f} µm"
        )
    for m, f in zip(rec, fit_l, strict=True):
        dd = np.array(
            [m.heating[k] - f.heating[k] for k in m.heating if k in f.heating]
            + [m.cooling[k] - f.cooling[k] for k in m.cooling if k in f.cooling]
        )
        print(
            f"fitted - recorded, loop {m.peak_v:.3f} V: branches RMS {np.sqrt(np.mean(dd**2)) * 1e3:.2f} µm, "
            f"max {np.abs(dd).max() * 1e3:.2f} µm; increase {(f.increase_mm - m.increase_mm) * 1e3:+.1f} µm"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", choices=("1000s", "short", "full", "nodes"), default="1000s")
    ap.add_argument("--seed", type=int, default=3, help="sensor noise seed")
    ap.add_argument("--loops", action="store_true", help="print the loop figures")
    ap.add_argument("--starts", type=int, default=2, help="optimiser starts (CLI default 2)")
    ap.add_argument(
        "--free-also",
        default="",
        help="comma-separated parameters freed besides the default set, e.g. 'increase_drop_k[*]'",
    )
    ap.add_argument("--workers", type=int, default=None, help="processes (default: fit's choice)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.profile == "nodes":
        return node_bench(args)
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
    if args.profile == "1000s":
        dur = DURATION_S  # the recipe's first 1000 s
    elif args.profile == "short":
        peaks = (peaks[0], peaks[3], peaks[5])
        dur = triangles_duration_s(peaks, slope, start) + 5.0
    with tempfile.TemporaryDirectory() as tmp:
        path = synth_run(
            Path(tmp) / "run",
            truth,
            rig_preset("ch6"),
            triangles_duty(peaks, slope, start_s=start),
            dur,
            seed=args.seed,
            pulse_us=DEFAULT_PULSE_US if pulse else 0.0,
            preset_name="ch6",
            mode="profile",
        )
        data, res, elapsed, load0 = _timed_fit(path, base, free, args)
    out = {
        "profile": {
            "1000s": "configs/profile_ch6.yaml, its first 1000 s",
            "short": "three of configs/profile_ch6.yaml's triangles",
            "full": "configs/profile_ch6.yaml's six triangles",
        }[args.profile],
        "slope_v_s": round(slope, 6),
        "pulse": pulse,
        **_figures(data, res, elapsed, load0, args.starts, truth),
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
    if args.loops:
        print_loops(data, res)
    return 0


def pulses_duty(pulses: tuple[float, ...], period_s: float, start_s: float = 5.0):
    """Duty 1 for pulses[i] seconds from start_s + i period_s, else 0."""

    def f(t: float) -> float:
        i = int((t - start_s) // period_s)
        if t < start_s or i >= len(pulses):
            return 0.0
        return 1.0 if (t - start_s - i * period_s) < pulses[i] - 1e-9 else 0.0

    return f


def node_bench(args: argparse.Namespace) -> int:
    """``--profile nodes``: 1000 s of binary cycles of sma1_nodes, fitted from an off base."""
    from dataclasses import replace

    truth = preset("sma1_nodes")
    base = replace(truth, h0_w_m2k=truth.h0_w_m2k * 1.15, as_c=truth.as_c + 2.0,
                   af_c=truth.af_c - 3.0, ms_c=truth.ms_c + 2.0, e_c=truth.e_c + 2.0,
                   mf_c=truth.mf_c - 2.0, stroke_m=truth.stroke_m * 0.95,
                   end_heat_capacity_j_k=truth.end_heat_capacity_j_k * 2.0, ttr_spread_k=3.0)
    free = default_free(base) + [n for n in args.free_also.split(",") if n.strip()]
    with tempfile.TemporaryDirectory() as tmp:
        path = synth_run(Path(tmp) / "run", truth, rig_preset("sma1"),
                         pulses_duty(NODE_PULSES, NODE_PERIOD_S), DURATION_S, seed=args.seed,
                         preset_name="sma1_nodes", mode="binary")
        data, res, elapsed, load0 = _timed_fit(path, base, free, args)
    out = {
        "profile": f"sma1_nodes, binary pulses {list(NODE_PULSES)} s every {NODE_PERIOD_S:g} s",
        **_figures(data, res, elapsed, load0, args.starts, truth),
    }
    if args.json:
        print(json.dumps(out, indent=2, default=str))
        return 0
    print(f"fit of a {out['duration_s']} s run ({out['profile']}, {data.n} frames): "
          f"{elapsed:.1f} s ({'within' if out['within_target'] else 'OVER'} the "
          f"{TARGET_S:.0f} s target), {res.nfev} evaluations, {args.starts} start(s), "
          f"load average {load0:.2f} on {os.cpu_count()} CPUs")
    print(f"RMS displacement {res.runs[0].rms_disp_mm * 1e3:.2f} µm "
          f"(noise {res.runs[0].sigma_disp_mm * 1e3:.2f} µm)")
    for n, p in out["params"].items():
        print(f"  {n:<22} fit {p['fit']:<12.6g} +- {p['sigma']:<10.3g} truth {p['truth']:<12.6g} "
              f"{p['status']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
