"""The simulated plant's figures that docs/simulator.md quotes beyond the calibration table.

    PYTHONPATH=src python benchmarks/plant_figures.py [--presets sma1_nodes,sma2_nodes,lumped]
        [--only sensitivity,pulse,sma2_3s,strokes] [--nodes N] [--json]

Re-run it after the plant changes (``smarig calibrate-presets``) and paste its tables
into docs/simulator.md. Each section says how it is measured:

- ``sensitivity``: the binary cycle (SMA1-like wires 5 s, SMA2-like 3 s, 5 V) at ambients
  22-30 °C, and with the measurement pulse doubled (2.2 ms per 50 ms); noise-free kernel
  runs (:func:`smarig.plant.fastsim.binary`, two-wire rig settled with the pulse) analysed
  by :func:`smarig.analysis.cycle.cycle_figures`. Slope per kelvin: least squares over
  the five ambients.
- ``pulse``: the measurement pulse's delay of the martensite finish, measured the way a
  user does: ``smarig run binary`` on sim:// with ``rig.pulse=true`` and ``=false``
  (110 s, seed 1), then ``smarig analyze --json``; delay = mf_s(on) - mf_s(off).
- ``sma2_3s``: a 3 s, 5 V pulse of the SMA2 wire through ``smarig run binary`` on sim://
  (seeds 0-2), then ``smarig identify``: accepted or refused, stroke and corners.
- ``strokes``: SMA1's maximum displacement, its displacement at heating off (the stroke
  the wire gives while it is still heated, over the pre-heating level) and T_cd against
  heating time 3-10 s (noise-free kernel runs). ``--nodes N`` replaces the node wires'
  node count (24) with N, all else as calibrated: does a finer wire resolve the clamps'
  cooling of its ends, and does that change the stroke's growth?
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
AMBIENTS = (22.0, 24.0, 26.0, 28.0, 30.0)
PULSE_S = 1.1e-3


def _pair(name: str) -> tuple[str, str]:
    """The two wires of a rig built around preset ``name`` (its SMA1 and SMA2 variants)."""
    from smarig.plant.params import PRESETS

    if name == "lumped":  # the lumped SMA2 is `sma2` while the defaults are lumped
        return "lumped", "lumped_sma2" if "lumped_sma2" in PRESETS else "sma2"
    if name.endswith("_nodes"):
        return "sma1_nodes", "sma2_nodes"
    return "sma1", "sma2"


def _cycle(wires, index: int, heat_s: float, ambient: float, pulse_s: float,
           n_nodes: int | None = None) -> dict:
    from smarig.analysis.cycle import cycle_figures
    from smarig.plant import fastsim
    from smarig.plant.params import RIG_PRESETS, preset

    ws = [preset(w, ambient_c=ambient) for w in wires]
    if n_nodes is not None:
        ws = [replace(w, n_nodes=n_nodes) if w.n_nodes > 1 else w for w in ws]
    r = fastsim.binary(ws, RIG_PRESETS["sma1"], index, heat_s, pulse_s=pulse_s, post_s=200.0)
    cf = cycle_figures(r.t_s, r.disp_mm, 5.0, 5.0 + heat_s)
    t, d = np.asarray(r.t_s), np.asarray(r.disp_mm)
    base = float(np.mean(d[t < 5.0]))
    off = float(d[np.searchsorted(t, 5.0 + heat_s - 1e-9) - 1]) - base
    return {
        "cycle_s": cf.cycle_s,
        "T_cd_s": cf.T_cd_s,
        "T_df_s": cf.T_df_s,
        "max_disp_mm": cf.max_disp_mm,
        "off_mm": off,
    }


def sensitivity(presets: list[str]) -> dict:
    out = {}
    for name in presets:
        pair = _pair(name)
        for index, heat in ((0, 5.0), (1, 3.0)):
            wire = pair[index]
            if wire in out:
                continue
            cyc = [_cycle(pair, index, heat, a, PULSE_S)["cycle_s"] for a in AMBIENTS]
            slope = float(np.polyfit(AMBIENTS, cyc, 1)[0])
            base = _cycle(pair, index, heat, 24.0, PULSE_S)
            dbl = _cycle(pair, index, heat, 24.0, 2 * PULSE_S)
            out[wire] = {
                "heat_s": heat,
                "cycle_s": dict(zip(AMBIENTS, cyc, strict=True)),
                "per_k": slope,
                "pulse": base,
                "pulse_doubled": dbl,
            }
    return out


def _smarig(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "smarig", *args], capture_output=True, text=True, cwd=ROOT
    )


def pulse_delay(presets: list[str], tmp: Path) -> dict:
    out = {}
    for name in presets:
        wire = _pair(name)[0]
        mf = {}
        for on in ("true", "false"):
            d = tmp / f"pd_{wire}_{on}"
            r = _smarig(
                "run",
                "binary",
                "--port",
                f"sim://?wires={wire}&ambient=24&seed=1",
                "--recipe",
                "configs/binary.yaml",
                "--duration",
                "110",
                "--set",
                f"rig.pulse={on}",
                "--out",
                str(d),
                "--quiet",
            )
            if r.returncode != 0:
                raise SystemExit(f"smarig run failed ({wire}, pulse={on}): {r.stderr}")
            a = json.loads(_smarig("analyze", str(d), "--json").stdout)
            mf[on] = float(a["cycles"][0]["mf_s"])
        out[wire] = {
            "mf_on_s": mf["true"],
            "mf_off_s": mf["false"],
            "delay_s": mf["true"] - mf["false"],
        }
    return out


def sma2_3s(presets: list[str], tmp: Path) -> dict:
    out = {}
    for name in presets:
        a, b = _pair(name)
        rows = []
        for seed in (0, 1, 2):
            d = tmp / f"s2_{b}_{seed}"
            r = _smarig(
                "run",
                "binary",
                "--port",
                f"sim://?wires={a},{b}&ambient=24&seed={seed}",
                "--recipe",
                "configs/binary.yaml",
                "--set",
                "controller.heat_s=3",
                "--set",
                "rig.wires=[{name: sma1, preset: sma1}, {name: sma2, preset: sma2}]",
                "--set",
                "controller.wires=[sma2]",
                "--out",
                str(d),
                "--quiet",
            )
            if r.returncode != 0:
                raise SystemExit(f"smarig run failed ({b}, seed {seed}): {r.stderr}")
            ident = _smarig("identify", str(d), "--wire", "sma2", "--json")
            if ident.returncode == 0:
                w = json.loads(ident.stdout)["wires"][0]
                rows.append({"seed": seed, "accepted": True, **w})
            else:
                rows.append({"seed": seed, "accepted": False, "error": ident.stderr.strip()[-300:]})
        out[b] = rows
    return out


def strokes(presets: list[str], n_nodes: int | None = None) -> dict:
    out = {}
    for name in presets:
        pair = _pair(name)
        rows = {}
        for heat in (3.0, 3.5, 4.0, 4.5, 5.0, 6.0, 7.0, 8.0, 10.0):
            c = _cycle(pair, 0, heat, 24.0, PULSE_S, n_nodes)
            rows[heat] = {k: c[k] for k in ("max_disp_mm", "off_mm", "T_cd_s")}
        key = pair[0] if n_nodes is None or name == "lumped" else f"{pair[0]} ({n_nodes} nodes)"
        out[key] = rows
    return out


def markdown(res: dict) -> str:
    lines = []
    if "sensitivity" in res:
        lines += [
            "| wire (heating) | "
            + " | ".join(f"{a:g} °C" for a in AMBIENTS)
            + " | per K | cycle / T_df, pulse 1.1 ms | doubled 2.2 ms |",
            "|---" * (len(AMBIENTS) + 4) + "|",
        ]
        for w, v in res["sensitivity"].items():
            cyc = " | ".join(f"{c:.1f}" for c in v["cycle_s"].values())
            lines.append(
                f"| {w} ({v['heat_s']:g} s) | {cyc} | {v['per_k']:+.2f} s/K | "
                f"{v['pulse']['cycle_s']:.1f} / {v['pulse']['T_df_s']:.1f} s | "
                f"{v['pulse_doubled']['cycle_s']:.1f} / "
                f"{v['pulse_doubled']['T_df_s']:.1f} s |"
            )
        lines.append("")
    if "pulse" in res:
        lines += ["| plant | mf_s with pulse | mf_s without | delay |", "|---|---|---|---|"]
        for w, v in res["pulse"].items():
            lines.append(
                f"| `{w}` | {v['mf_on_s']:.2f} s | {v['mf_off_s']:.2f} s | "
                f"**{v['delay_s']:.2f} s** |"
            )
        lines.append("")
    if "sma2_3s" in res:
        lines += [
            "| wire | seed | identify | stroke | R_mf / R_as / R_af / R_ms (ohm) |",
            "|---|---|---|---|---|",
        ]
        for w, rows in res["sma2_3s"].items():
            for r in rows:
                if r["accepted"]:
                    lines.append(
                        f"| {w} | {r['seed']} | accepted | {r['stroke_mm']:.3f} mm | "
                        f"{r['R_mf_ohm']:.4f} / {r['R_as_ohm']:.4f} / "
                        f"{r['R_af_ohm']:.4f} / {r['R_ms_ohm']:.4f} |"
                    )
                else:
                    lines.append(f"| {w} | {r['seed']} | refused | | {r['error'][:80]} |")
        lines.append("")
    if "strokes" in res:
        for w, rows in res["strokes"].items():
            lines += [
                f"| {w}: heating (s) | " + " | ".join(f"{h:g}" for h in rows) + " |",
                "|---" * (len(rows) + 1) + "|",
                "| max displacement (mm) | "
                + " | ".join(f"{r['max_disp_mm']:.3f}" for r in rows.values())
                + " |",
                "| at heating off (mm) | "
                + " | ".join(f"{r['off_mm']:.3f}" for r in rows.values())
                + " |",
                "| T_cd (s) | " + " | ".join(f"{r['T_cd_s']:.2f}" for r in rows.values()) + " |",
                "",
            ]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", default="sma1_nodes,lumped")
    ap.add_argument("--only", default="sensitivity,pulse,sma2_3s,strokes")
    ap.add_argument("--nodes", type=int, default=None,
                    help="strokes: the node wires with this many nodes (1..64) instead of 24")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    presets = [p for p in args.presets.split(",") if p]
    only = set(args.only.split(","))
    res: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        if "sensitivity" in only:
            res["sensitivity"] = sensitivity(presets)
        if "pulse" in only:
            res["pulse"] = pulse_delay(presets, Path(tmp))
        if "sma2_3s" in only:
            res["sma2_3s"] = sma2_3s(presets, Path(tmp))
        if "strokes" in only:
            res["strokes"] = strokes(presets, args.nodes)
    print(json.dumps(res, indent=1, default=str) if args.json else markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
