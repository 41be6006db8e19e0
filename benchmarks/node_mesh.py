"""Node-wire meshes (equal or graded nodes) against a fine wire: the figures and the speed.

    PYTHONPATH=src python benchmarks/node_mesh.py [--meshes 12:1.5,24,48,64] [--ref 48]
        [--ambients 24] [--no-speed] [--json]

A mesh is ``N`` (N equal nodes) or ``N:G`` (N nodes, ``node_grading`` G: each node G
times longer than its neighbour nearer the clamp; ``smarig.plant.kernel.node_lengths``).
It replaces ``n_nodes`` and ``node_grading`` of both node wires (``sma1_nodes``,
``sma2_nodes``), all else as calibrated. Per mesh, noise-free kernel runs
(:func:`smarig.plant.fastsim.binary` on the two-wire rig settled with the measurement
pulse, analysed by :func:`smarig.analysis.cycle.cycle_figures`):

- SMA1's binary cycle at 5 V for 4, 5, 6 and 10 s: largest displacement and T_cd;
- SMA2's 3 s cycle: cycle time, T_cd, largest displacement;
- with ``--ambients`` other than 24 °C: both wires' cycle times (SMA1 5 s, SMA2 3 s)
  at each ambient (the cycle's end hangs on the wires' last, lowest-Mf parts);
- the largest displacement each wire holds at a constant duty (``hold_max_mm`` of
  :mod:`smarig.plant.calibrate`, the other wire idle), when that function exists;
- the speed: simulated seconds per wall second of the two-wire rig with the time loop
  in the kernel (``smarig.plant.bench.rig_loop_speedup``, best of 3 runs of 400 s of
  its schedule), and the lumped rig's in the same run with the ratio.

The table gives each figure and, below it, its difference from the ``--ref`` mesh.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from typing import Any

HEATS = (4.0, 5.0, 6.0, 10.0)


def parse_mesh(spec: str) -> dict[str, Any]:
    n, _, g = spec.partition(":")
    return {"n_nodes": int(n), "node_grading": float(g) if g else 1.0}


def figures(spec: str, ambients: tuple[float, ...]) -> dict[str, float]:
    from smarig.analysis.cycle import cycle_figures
    from smarig.plant import calibrate, fastsim
    from smarig.plant.params import RIG_PRESETS, preset

    rig = RIG_PRESETS["sma1"]
    kw = parse_mesh(spec)
    a, b = (replace(preset(x), **kw) for x in ("sma1_nodes", "sma2_nodes"))
    out: dict[str, float] = {}
    hold = getattr(calibrate, "hold_max_mm", None)
    if hold is not None:
        out["hold_sma1_mm"] = float(hold(a, rig, b))
        out["hold_sma2_mm"] = float(hold(b, rig, a))
    for h in HEATS:
        r = fastsim.binary([a, b], rig, 0, h, post_s=200.0)
        cf = cycle_figures(r.t_s, r.disp_mm, 5.0, 5.0 + h)
        out[f"sma1_{h:g}s_max_mm"] = cf.max_disp_mm
        out[f"sma1_{h:g}s_T_cd_s"] = cf.T_cd_s
    r = fastsim.binary([a, b], rig, 1, 3.0, post_s=200.0)
    cf = cycle_figures(r.t_s, r.disp_mm, 5.0, 8.0)
    out["sma2_3s_cycle_s"] = cf.cycle_s
    out["sma2_3s_T_cd_s"] = cf.T_cd_s
    out["sma2_3s_max_mm"] = cf.max_disp_mm
    for amb in ambients:
        if amb == 24.0:
            continue
        wa, wb = (replace(w, ambient_c=amb) for w in (a, b))
        for name, idx, h in (("sma1_5s", 0, 5.0), ("sma2_3s", 1, 3.0)):
            r = fastsim.binary([wa, wb], rig, idx, h, post_s=300.0)
            cf = cycle_figures(r.t_s, r.disp_mm, 5.0, 5.0 + h)
            out[f"{name}_cycle_s_at_{amb:g}C"] = cf.cycle_s
    return out


def speed(specs: list[str]) -> dict[str, float]:
    from smarig.plant import bench

    out = {"lumped": bench.rig_loop_speedup(("lumped", "lumped"))}
    for s in specs:
        out[s] = bench.rig_loop_speedup(("sma1_nodes", "sma2_nodes"), **parse_mesh(s))
    return out


def markdown(res: dict[str, dict[str, float]], ref: str, rates: dict[str, float]) -> str:
    keys = list(next(iter(res.values())))
    specs = list(res)
    lines = ["| figure | " + " | ".join(specs) + " |", "|---" * (len(specs) + 1) + "|"]
    for k in keys:
        cells = []
        for s in specs:
            v = res[s][k]
            d = v - res[ref][k] if ref in res else float("nan")
            unit = 4 if k.endswith("_mm") else 2
            cells.append(f"{v:.{unit}f}" + ("" if s == ref else f" ({d:+.{unit}f})"))
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    if rates:
        lum = rates["lumped"]
        cells = [f"{rates[s]:,.0f}x (lumped / this {lum / rates[s]:.2f})" for s in specs]
        lines.append("| rig_loop_speedup | " + " | ".join(cells) + " |")
        lines.append("")
        lines.append(f"lumped rig in the same run: {lum:,.0f}x")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--meshes",
        default="12:1.5,24,48,64",
        help="comma-separated meshes N or N:G (default 12:1.5,24,48,64)",
    )
    ap.add_argument("--ref", default="48", help="the mesh the others are compared with")
    ap.add_argument(
        "--ambients",
        default="24",
        help="comma-separated ambients, °C, for the cycle times (default 24)",
    )
    ap.add_argument("--no-speed", action="store_true", help="skip the speed runs")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    specs = [s for s in args.meshes.split(",") if s]
    ambients = tuple(float(a) for a in args.ambients.split(",") if a)
    res = {s: figures(s, ambients) for s in specs}
    rates = {} if args.no_speed else speed(specs)
    if args.json:
        print(json.dumps({"figures": res, "rig_loop_speedup": rates}, indent=1))
    else:
        print(markdown(res, args.ref, rates))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
