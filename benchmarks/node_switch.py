"""Where the node wires stand as the simulated rig's wires: the shipped recipes run on them.

    PYTHONPATH=src python benchmarks/node_switch.py [--seed N] [--prdfc-set KEY=VALUE ...]
        [--prfc-set KEY=VALUE ...] [--wire-set FIELD=VALUE ...] [--presets DIR]
        [--only prfc] [--keep DIR] [--json]

What docs/simulator.md ("Switching the defaults") tabulates, measured the way a lab would
try new wires, through the CLI only:

1. configs/*.yaml and configs/rigs/ are copied to a scratch directory with every
   ``preset: sma1`` / ``preset: sma2`` replaced by ``sma1_nodes`` / ``sma2_nodes``;
2. ``smarig commission --port 'sim://?wires=sma1_nodes,sma2_nodes&seed=N'`` writes the
   copy's rig fragment (rigs/sim-sma.yaml), as ``scripts/commission-sim.sh`` does for the
   defaults (when it stops, nothing is written and the runs use the copied shipped
   fragment, commissioned on the lumped wires: the table says so);
3. ``smarig run`` of prfc.yaml, prdfc_{step,ramp,square}.yaml (with ``--prdfc-set``,
   default the two opt-in PRDFC keys ``controller.hold_cap_factor=1.05``,
   ``controller.stall_s=1``, ``controller.stall_mm=0.01``) and displacement_{step,ramp,
   square}.yaml on the same port, each analysed by ``smarig analyze --json``;
4. the binary baseline of each wire (SMA1 5 s, SMA2 3 s at 5 V) is the noise-free kernel run
   of the calibration (:func:`smarig.plant.fastsim.binary`, analysed by
   :func:`smarig.analysis.cycle.cycle_figures`), as in the calibration table.

``--wire-set FIELD=VALUE`` (repeatable) changes a ``WireParams`` field of *both* node
wires, for a sensitivity: the wires become preset files (``base: sma1_nodes`` plus the
fields) that the port, the recipes' ``preset:`` (so the heat budget knows the same wire)
and the binary baseline all use, and the copy is commissioned on them. ``--prfc-set``
passes ``--set`` to the PRFC run; ``--only prfc`` skips the PRDFC and displacement runs.
``--presets DIR`` runs the node wires of a calibration variant instead, the
``sma1_nodes.yaml``/``sma2_nodes.yaml`` that ``smarig calibrate-presets --fix ... --bound
... --out-dir DIR`` wrote (the two options together: a variant of the model, fitted, then
judged by the closed loops).

Printed: the commissioning's device time; PRFC's mean cycle (last cycle left out, as
``tests/control/test_prfc_sim.py`` does), its largest T_cd and its gain over binary per
wire; per reference PRDFC's RMSE over the displacement loop's and how much earlier PRDFC
finishes cooling after the final fall; and each run's status. The floors beside them are
those of the PRFC and PRDFC issues (PRFC: 20 % and 4 s; PRDFC: a ratio of 1.5, cooling
2 s earlier on the step and 5 s on the ramp and square).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WIRES = ("sma1", "sma2")
HEAT_S = {"sma1": 5.0, "sma2": 3.0}
PRDFC_SET = ("controller.hold_cap_factor=1.05", "controller.stall_s=1", "controller.stall_mm=0.01")
REFS = ("step", "ramp", "square")
COOL_FLOOR_S = {"step": 2.0, "ramp": 5.0, "square": 5.0}


def _smarig(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "smarig", *args], capture_output=True, text=True, cwd=ROOT
    )


def scratch_configs(dst: Path, presets: dict[str, str] | None = None) -> None:
    """The shipped recipes with the node presets, and a copy of their rig fragments.

    ``presets`` maps ``sma1``/``sma2`` to the preset each recipe names instead
    (default ``sma1_nodes``/``sma2_nodes``; a ``file:PATH`` for ``--wire-set``).
    """
    names = presets or {w: f"{w}_nodes" for w in WIRES}
    (dst / "rigs").mkdir(parents=True, exist_ok=True)
    for f in (ROOT / "configs").glob("*.yaml"):
        text = re.sub(r"preset: (sma[12])\b", lambda m: f"preset: {names[m.group(1)]}", f.read_text())
        (dst / f.name).write_text(text)
    for f in (ROOT / "configs" / "rigs").glob("*.yaml"):
        shutil.copy(f, dst / "rigs" / f.name)
    for f in (ROOT / "configs").glob("*.csv"):
        shutil.copy(f, dst / f.name)


def _status(stdout: str, stderr: str) -> str:
    for line in (stdout + stderr).splitlines():
        if line.startswith("status:") or line.startswith("error:"):
            return line.split(":", 1)[1].strip()[:120]
    return ""


def _analyze(run_dir: Path) -> dict:
    p = _smarig("analyze", str(run_dir), "--json")
    return json.loads(p.stdout) if p.returncode == 0 and p.stdout.strip() else {}


def wire_files(dst: Path, wire_set: tuple[str, ...]) -> dict[str, str]:
    """``{sma1: file:PATH, sma2: ...}``: each node wire with the ``FIELD=VALUE`` overrides."""
    import yaml

    fields = {}
    for kv in wire_set:
        key, sep, val = kv.partition("=")
        if not sep or not key.strip():
            raise SystemExit(f"--wire-set {kv!r}: expected FIELD=VALUE")
        fields[key.strip()] = yaml.safe_load(val)
    out = {}
    for w in WIRES:
        path = dst / f"{w}_nodes-variant.yaml"
        path.write_text(yaml.safe_dump({"base": f"{w}_nodes", "name": f"{w}_nodes", **fields}))
        out[w] = f"file:{path}"
    return out


def binary_baseline(names: dict[str, str] | None = None) -> dict[str, object]:
    from smarig.analysis.cycle import cycle_figures
    from smarig.plant import fastsim
    from smarig.plant.params import RIG_PRESETS, preset

    names = names or {w: f"{w}_nodes" for w in WIRES}
    ws = [preset(names["sma1"]), preset(names["sma2"])]  # a name or file:PATH
    out = {}
    for k, w in enumerate(WIRES):
        r = fastsim.binary(ws, RIG_PRESETS["sma1"], k, HEAT_S[w])
        out[w] = cycle_figures(r.t_s, r.disp_mm, 5.0, 5.0 + HEAT_S[w])
    return out


def measure(
    work: Path,
    seed: int,
    prdfc_set: tuple[str, ...],
    prfc_set: tuple[str, ...] = (),
    wire_set: tuple[str, ...] = (),
    only: str | None = None,
    presets: Path | None = None,
) -> dict:
    cfg = work / "configs"
    if presets is not None:
        names = {w: f"file:{(presets / f'{w}_nodes.yaml').resolve()}" for w in WIRES}
        for n in names.values():
            if not Path(n[len("file:"):]).is_file():
                raise SystemExit(f"--presets {presets}: no {Path(n).name} (smarig calibrate-presets --out-dir)")
    elif wire_set:
        names = wire_files(work, wire_set)
    else:
        names = {w: f"{w}_nodes" for w in WIRES}
    scratch_configs(cfg, names)
    port = f"sim://?wires={names['sma1']},{names['sma2']}&seed={seed}"
    res: dict = {
        "seed": seed,
        "prdfc_set": list(prdfc_set),
        "prfc_set": list(prfc_set),
        "wire_set": list(wire_set),
        "only": only,
        "presets": None if presets is None else str(presets),
    }
    p = _smarig(
        "commission",
        "--port",
        port,
        "--recipe",
        str(cfg / "prfc.yaml"),
        "--out",
        str(cfg / "rigs" / "sim-sma.yaml"),
        "--work",
        str(work / "commission"),
        "--fresh",
    )
    m = re.search(r"rig device time ([0-9.]+) s", p.stdout)
    res["commission"] = {
        "rc": p.returncode,
        "device_s": float(m.group(1)) if m else None,
        "error": "" if p.returncode == 0 else (p.stdout + p.stderr).strip().splitlines()[-1][:160],
        # which rig fragment the runs below hold and switch on
        "fragment": "commissioned" if p.returncode == 0 else "shipped (lumped wires)",
    }
    runs: dict = {}
    plan = [("prfc", "prfc", prfc_set)]
    if only != "prfc":
        plan += [(f"prdfc_{k}", "prdfc", prdfc_set) for k in REFS]
        plan += [(f"displacement_{k}", "displacement", ()) for k in REFS]
    for name, mode, extra in plan:
        sets = [a for kv in extra for a in ("--set", kv)]
        out = work / name
        p = _smarig(
            "run",
            mode,
            "--port",
            port,
            "--recipe",
            str(cfg / f"{name}.yaml"),
            "--out",
            str(out),
            "--quiet",
            *sets,
        )
        runs[name] = {
            "rc": p.returncode,
            "status": _status(p.stdout, p.stderr),
            "analysis": _analyze(out) if out.exists() else {},
        }
    res["runs"] = runs
    base = binary_baseline(names)
    prfc = {}
    cycles = runs["prfc"]["analysis"].get("cycles", [])
    for w in WIRES:
        cs = [c for c in cycles if c["wire"] == w]
        if len(cs) < 2:
            prfc[w] = None
            continue
        mean = sum(c["cycle_s"] for c in cs[:-1]) / (len(cs) - 1)
        b = base[w].cycle_s
        prfc[w] = {
            "cycles": len(cs),
            "mean_cycle_s": mean,
            "binary_cycle_s": b,
            "gain_pct": 100.0 * (b - mean) / b,
            "max_T_cd_s": max(c["T_cd_s"] for c in cs),
        }
    res["prfc"] = prfc
    prdfc: dict = {}
    for k in REFS if only != "prfc" else ():
        a = runs[f"prdfc_{k}"]["analysis"].get("tracking") or {}
        d = runs[f"displacement_{k}"]["analysis"].get("tracking") or {}
        row: dict = {"status": runs[f"prdfc_{k}"]["status"]}
        if runs[f"prdfc_{k}"]["rc"] == 0 and a and d:
            row["rmse_ratio"] = a["rmse_mm"] / d["rmse_mm"]
            row["rmse_mm"] = (a["rmse_mm"], d["rmse_mm"])
            if a.get("cooling_done_s") is not None and d.get("cooling_done_s") is not None:
                row["cooling_s"] = (a["cooling_done_s"], d["cooling_done_s"])
                row["earlier_s"] = d["cooling_done_s"] - a["cooling_done_s"]
        prdfc[k] = row
    res["prdfc"] = prdfc
    return res


def markdown(res: dict) -> str:
    c = res["commission"]
    head = f"seed {res['seed']}; PRDFC with {' '.join(res['prdfc_set']) or '(no --set)'}"
    if res.get("prfc_set"):
        head += f"; PRFC with {' '.join(res['prfc_set'])}"
    if res.get("wire_set"):
        head += f"; both node wires with {' '.join(res['wire_set'])}"
    if res.get("presets"):
        head += f"; the node wires of {res['presets']}"
    lines = [
        head,
        "",
        "| what | node wires | floor |",
        "|---|---|---|",
    ]
    dev = f"{c['device_s']:.0f} s of device time" if c["device_s"] else "stopped"
    err = "" if c["rc"] == 0 else ": " + c["error"]
    lines.append(f"| commissioning, both wires | {dev}{err} | 900 s |")
    if c["rc"] != 0:
        # nothing was written over the copy's fragment: the runs below hold and switch on
        # the shipped configs/rigs/sim-sma.yaml, commissioned on the lumped wires
        lines.append("| (the runs below) | on the shipped rig fragment, commissioned on the "
                     "lumped wires: not this variant's own hold duties and phase "
                     "resistances | |")
    for w in WIRES:
        p = res["prfc"].get(w)
        if p is None:
            lines.append(f"| PRFC {w} | {res['runs']['prfc']['status']} | 20 %, 4 s |")
            continue
        lines.append(
            f"| PRFC {w}: mean cycle, gain over binary, largest T_cd | "
            f"{p['mean_cycle_s']:.1f} s against {p['binary_cycle_s']:.1f} s: "
            f"{p['gain_pct']:.1f} %, {p['max_T_cd_s']:.2f} s | 20 %, 4 s |"
        )
    for k in REFS:
        if k not in res["prdfc"]:
            continue
        r = res["prdfc"][k]
        if "rmse_ratio" not in r:
            lines.append(f"| PRDFC {k} | {r['status']} | |")
            continue
        cool = (
            f"; cooling done {r['cooling_s'][0]:.1f} s against {r['cooling_s'][1]:.1f} s "
            f"({r['earlier_s']:+.1f} s earlier)"
            if "earlier_s" in r
            else ""
        )
        lines.append(
            f"| PRDFC {k}: RMSE over the displacement loop's | "
            f"{r['rmse_mm'][0]:.3f} / {r['rmse_mm'][1]:.3f} mm = {r['rmse_ratio']:.2f}"
            f"{cool} | 1.5; {COOL_FLOOR_S[k]:g} s earlier |"
        )
    for name, r in res["runs"].items():
        if r["rc"] != 0:
            lines.append(f"| {name} run | rc {r['rc']}: {r['status']} | |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--prdfc-set",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="PRDFC --set (repeatable; default: the hold cap and the stall rule)",
    )
    ap.add_argument("--prfc-set", action="append", default=[], metavar="KEY=VALUE",
                    help="PRFC --set (repeatable)")
    ap.add_argument("--wire-set", action="append", default=[], metavar="FIELD=VALUE",
                    help="a WireParams field of both node wires (repeatable)")
    ap.add_argument("--presets", type=Path, default=None, metavar="DIR",
                    help="the node wires of a calibration variant (calibrate-presets --out-dir)")
    ap.add_argument("--only", choices=("prfc",), default=None,
                    help="run PRFC only (no PRDFC or displacement runs)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the runs in this directory")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    prdfc_set = tuple(a.prdfc_set) if a.prdfc_set is not None else PRDFC_SET
    if a.presets is not None and a.wire_set:
        ap.error("--presets and --wire-set are exclusive (fit the variant with --fix instead)")
    opts = {"prfc_set": tuple(a.prfc_set), "wire_set": tuple(a.wire_set), "only": a.only,
            "presets": a.presets}
    if a.keep is not None:
        a.keep.mkdir(parents=True, exist_ok=False)
        res = measure(a.keep, a.seed, prdfc_set, **opts)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            res = measure(Path(tmp), a.seed, prdfc_set, **opts)
    print(json.dumps(res, indent=1, default=str) if a.json else markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
