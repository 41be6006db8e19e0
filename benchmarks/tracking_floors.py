"""Tracking floors of the model-based tracker against the displacement PI (docs/tracking.md).

Everything on sim://, re-measured from scratch by this one command:

    .venv/bin/python benchmarks/tracking_floors.py --out /tmp/tracking-floors

1. Record the fit inputs on the rig the tracking runs use: a binary run and a
   voltage-triangle run of the driven wire (benchmarks/tracking/fit_*.yaml).
2. ``smarig fit`` them (``--base`` another preset than the simulated wire, so the
   model is an equivalent wire, not the truth) into ``fit.yaml``.
3. For each reference (sine 0.01 Hz over 0.1-0.7 mm, staircase with inner
   reversals, triangle 0.02 Hz): ``smarig run tracking`` with
   ``controller.model=file:fit.yaml``; ``smarig run displacement`` (shipped gains,
   the same wire only) on the same reference; and the tracker again with the
   simulated ambient ``--ambient-off`` K above the recipe's (the model's) ambient.
4. The sine tracker once more through ``avrsim://`` (the real firmware in simavr).
5. ``smarig analyze --json`` on each run; a table and ``floors.json``.

The floors (docs/tracking.md): sine RMSE <= 0.5x the PI's and <= 0.03 mm; staircase RMSE
<= 0.5x the PI's and no overshoot above 0.05 mm at any step or reversal;
triangle RMSE <= 0.6x the PI's. RMSE here is ``rmse_full_mm`` (the whole
reference, rising and falling legs), and, second, ``rmse_feasible_mm``: the same
without the stretches the tracker's feasibility check flagged (a step down
is never feasible: free cooling takes seconds), for the PI run too. The
ambient-off runs are compared with a PI run at the same ambient.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RIG = {
    "wires": [
        {"name": "sma1", "preset": "sma1", "r_shunt_ohm": 1.1},
        {"name": "sma2", "preset": "sma2", "r_shunt_ohm": 1.1},
    ],
    "sample_rate_hz": 20,
    "ambient_c": 24,
}

REFERENCES = {
    "sine": {"kind": "sine", "offset_mm": 0.4, "amplitude_mm": 0.3, "period_s": 100,
             "cycles": 2, "phase_deg": -90, "lead_s": 20, "start_s": 5},
    "staircase": {"kind": "staircase", "step_s": 25, "start_s": 5,
                  "levels_mm": [0.2, 0.4, 0.6, 0.45, 0.55, 0.3, 0.5, 0.25, 0.4, 0.15]},
    "triangle": {"kind": "triangle", "level_mm": 0.7, "low_mm": 0.1, "period_s": 50,
                 "cycles": 4, "start_s": 5},
}
FLOORS = {"sine": 0.5, "staircase": 0.5, "triangle": 0.6}
#: PRDFC on the same references, for the comparison (configs/prdfc_step.yaml's controller,
#: its phase resistances and first hold duties from the shipped sim:// rig fragment)
PRDFC = {"gains": {"kp": 1000, "ki": 300, "kd": 0}, "order": ["sma1", "sma2"],
         "margin_mm": 0.05, "handover_s": 2,
         "hold": {"kp": 4000, "ki": 200, "max_duty": 60, "learn_s": 10, "ceiling_factor": 1.1,
                  "ramp_ohm_s": 0.001}}
FRAGMENT = HERE.parent / "configs" / "rigs" / "sim-sma.yaml"


def smarig(*args: str) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("smarig")
    cmd = [str(exe), *args]
    print("+", " ".join(cmd), flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode not in (0, 4):
        sys.stderr.write(r.stdout + r.stderr)
        raise SystemExit(f"failed: {' '.join(cmd)}")
    return r


def recipe(path: Path, mode: str, ref: dict, ambient: float, extra: dict,
           include: Path | None = None) -> Path:
    from smarig.control.references import from_fields

    d = {k: v for k, v in ref.items() if k != "kind"}
    end = from_fields(ref["kind"], **d).end_s
    rig = dict(RIG, ambient_c=ambient)
    doc = {"mode": mode, "description": f"{mode} {ref['kind']} (benchmarks/tracking_floors.py)",
           "duration_s": float(round(end + 85)), "rig": rig,
           "filter": {"order": 3, "cutoff_hz": 2.0}, "interlocks": {"max_full_power_s": 15},
           "controller": {"reference": ref, "cool_s": 80, **extra}}
    if include is not None:
        doc = {"include": str(include), **doc}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


from smarig.analysis.tracking import infeasible_windows, tracking_figures  # noqa: E402
from smarig.record.reader import read_run  # noqa: E402


def figures(run: Path) -> dict:
    r = smarig("analyze", str(run), "--json")
    return json.loads(r.stdout)["tracking"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--wires", default="sma1,sma2", help="sim:// wires (the rig's presets)")
    ap.add_argument("--base", default="sma2", help="fit base preset (not the simulated wire)")
    ap.add_argument("--ambient-off", type=float, default=3.0, help="K, sim ambient above the model's")
    ap.add_argument("--only", default="", help="comma list of references (default: all)")
    ap.add_argument("--model", default="", help="use this model instead of fitting one")
    ap.add_argument("--no-avrsim", action="store_true",
                    help="skip the sine through avrsim:// (the firmware in simavr, ~40 s)")
    args = ap.parse_args()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    amb = float(RIG["ambient_c"])
    url = f"sim://?wires={args.wires}&seed={args.seed}"
    model = args.model
    if not model:
        fit = out / "fit.yaml"
        if not fit.exists():
            for name, mode in (("binary", "binary"), ("triangle", "profile")):
                run = out / f"fit-{name}"
                if not run.exists():
                    smarig("run", mode, "--port", url, "--recipe",
                           str(HERE / "tracking" / f"fit_{name}.yaml"), "--out", str(run),
                           "--quiet")
            smarig("fit", str(out / "fit-binary"), str(out / "fit-triangle"), "--wire", "sma1",
                   "--base", args.base, "--starts", "1", "--no-figure", "--out", str(fit))
        model = f"file:{fit}"
    rows = {}
    names = [n for n in REFERENCES if not args.only or n in args.only.split(",")]
    for name in names:
        ref = REFERENCES[name]
        res = {}
        trk = {"wire": "sma1", "model": model}
        for tag, mode, extra, port in (
            ("tracking", "tracking", trk, url),
            ("pi", "displacement", {"wires": ["sma1"]}, url),
            ("tracking_amb", "tracking", trk, f"{url}&ambient={amb + args.ambient_off:g}"),
            ("pi_amb", "displacement", {"wires": ["sma1"]},
             f"{url}&ambient={amb + args.ambient_off:g}"),
            ("prdfc", "prdfc", PRDFC, url),
        ):
            rec = recipe(out / f"{name}-{tag}.yaml", mode, ref, amb, extra,
                         FRAGMENT if mode == "prdfc" else None)
            run = out / f"{name}-{tag}"
            if not run.exists():
                smarig("run", mode, "--port", port, "--recipe", str(rec), "--out", str(run),
                       "--quiet")
            res[tag] = figures(run)
        # the PI runs judged on the same feasible samples as the tracker's run
        for pi_tag, trk_tag in (("pi", "tracking"), ("pi_amb", "tracking_amb"),
                                ("prdfc", "tracking")):
            ev = read_run(out / f"{name}-{trk_tag}").events
            pr = read_run(out / f"{name}-{pi_tag}")
            f = tracking_figures(pr.t, pr.col("disp_mm"), pr.col("ref_mm"),
                                 exclude=infeasible_windows(ev))
            res[pi_tag]["rmse_feasible_mm"] = f.rmse_feasible_mm
            res[pi_tag]["infeasible_s"] = f.infeasible_s
        rows[name] = res
    summary = {}
    print(f"\n{'reference':10} {'run':13} {'rmse':>7} {'max':>7} {'rise':>7} {'fall':>7} "
          f"{'overshoot':>9} {'feasible':>8} {'infeas_s':>8}  (mm, whole reference)")
    for name, res in rows.items():
        for tag, f in res.items():
            print(f"{name:10} {tag:13} {f['rmse_full_mm']:7.4f} {f['max_err_full_mm']:7.4f} "
                  f"{f['rmse_rising_mm']:7.4f} {f['rmse_falling_mm']:7.4f} "
                  f"{f['reversal_overshoot_mm']:9.4f} {f['rmse_feasible_mm'] or 0:8.4f} "
                  f"{f['infeasible_s'] or 0:8.1f}")

        def ratio(a: str, b: str, key: str, res: dict = res) -> float:
            return round(res[a][key] / res[b][key], 3)

        s = {"ratio": ratio("tracking", "pi", "rmse_full_mm"),
             "ratio_ambient_off": ratio("tracking_amb", "pi_amb", "rmse_full_mm"),
             "ratio_feasible": ratio("tracking", "pi", "rmse_feasible_mm"),
             "ratio_feasible_ambient_off": ratio("tracking_amb", "pi_amb", "rmse_feasible_mm"),
             "floor_ratio": FLOORS[name]}
        s["met"] = s["ratio"] <= FLOORS[name] and s["ratio_ambient_off"] <= FLOORS[name]
        s["met_feasible"] = (s["ratio_feasible"] <= FLOORS[name]
                             and s["ratio_feasible_ambient_off"] <= FLOORS[name])
        if name == "sine":
            s["met"] = s["met"] and max(res["tracking"]["rmse_full_mm"],
                                        res["tracking_amb"]["rmse_full_mm"]) <= 0.03
        if name == "staircase":
            s["met"] = s["met"] and max(res["tracking"]["reversal_overshoot_mm"],
                                        res["tracking_amb"]["reversal_overshoot_mm"]) <= 0.05
        summary[name] = s
        print(f"{name}: tracking/PI {s['ratio']} (ambient {args.ambient_off:+g} K: "
              f"{s['ratio_ambient_off']}), floor {FLOORS[name]}: {'met' if s['met'] else 'NOT met'}"
              f"; on the feasible samples {s['ratio_feasible']} "
              f"({s['ratio_feasible_ambient_off']}): "
              f"{'met' if s['met_feasible'] else 'NOT met'}")
    if "sine" in rows and not args.no_avrsim:
        # the same sine, the same model, through the real firmware (avrsim://)
        rec = out / "sine-tracking.yaml"
        run = out / "sine-tracking_avrsim"
        if not run.exists():
            smarig("run", "tracking", "--port", url.replace("sim://", "avrsim://"), "--recipe",
                   str(rec), "--out", str(run), "--quiet")
        f = figures(run)
        rows["sine"]["tracking_avrsim"] = f
        dev = f["rmse_full_mm"] / rows["sine"]["tracking"]["rmse_full_mm"] - 1.0
        summary["sine_avrsim"] = {"rmse_full_mm": f["rmse_full_mm"],
                                  "vs_sim_pct": round(100 * dev, 1), "met": abs(dev) <= 0.2}
        print(f"sine through avrsim://: RMSE {f['rmse_full_mm']:.4f} mm, {100 * dev:+.1f} % "
              f"against sim:// (floor 20 %): {'met' if abs(dev) <= 0.2 else 'NOT met'}")
    (out / "floors.json").write_text(json.dumps({"runs": rows, "floors": summary}, indent=1))
    print(f"wrote {out / 'floors.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
