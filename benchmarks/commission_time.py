"""Where a commissioning's device time goes: per wire, per run, per stage.

    python benchmarks/commission_time.py WORK_DIR

WORK_DIR is a ``smarig commission --work`` directory (e.g. runs/commission-sim-sma after
``bash scripts/commission-sim.sh --fresh``). Every run's device time is split by the
heated wire's recorded state (a ladder pulse that ran on into the hold scan counts up to
its turn in the ladder, the rest as the hold) (pre-heat wait, heating, cooling to the tail, the hold
scan's catch and steps, each check try's re-cooling, heating, settling and hold), so a
change to the procedure can be judged stage by stage. Reads the records only.
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from smarig.record import read_run


def stages(run_dir: Path, wire: str, t0: float = -np.inf, t1: float = np.inf) -> dict[str, float]:
    """Seconds of device time per recorded state of ``wire`` from ``t0`` to ``t1``
    (consecutive repeats of a state, e.g. the check tries' heating, add up)."""
    run = read_run(run_dir)
    t = run.t
    st = np.asarray(run.col(f"{wire}_state")).astype(str)
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.0))
    out: dict[str, float] = defaultdict(float)
    for ts, s, d in zip(t, st, dt, strict=True):
        if t0 <= ts < t1:
            out[s] += float(d)
    return dict(out)


def _continued_at(run_dir: Path) -> float | None:
    """When a ladder pulse ran on into the hold scan, else None."""
    ts = [float(e["t_s"]) for e in read_run(run_dir).events if e["kind"] == "continue"]
    return ts[0] if ts else None


def _line(name: str, parts: dict[str, float]) -> str:
    return (f"{name}: {sum(parts.values()):6.1f} s ("
            + ", ".join(f"{k} {v:.1f}" for k, v in parts.items()) + ")")


def main(argv: list[str]) -> int:
    work = Path(argv[0]) if argv else Path("runs/commission-sim-sma")
    total = 0.0
    for d in [work / "checks"]:
        if not (d / "summary.json").exists():
            continue
        s = float(read_run(d).summary.get("duration_s", 0.0))
        total += s
        print(f"checks: {s:.1f} s")
    # the wires' folders (not checks-N, nor the <wire>.old-N folders of --fresh)
    for wdir in sorted(p for p in work.iterdir() if p.is_dir() and "." not in p.name
                       and ((p / "hold").exists() or any(p.glob("pulse-*s")))):
        wire = wdir.name
        wire_s = 0.0
        ladder = 0.0
        print(f"== {wire}")
        hold_s, hold_parts = 0.0, {}
        for d in sorted(wdir.glob("pulse-*s")):
            t_c = _continued_at(d)
            if t_c is None:
                parts = stages(d, wire)
            else:  # the pulse up to its turn, then the hold scan it ran on into
                parts = stages(d, wire, t1=t_c)
                hold_parts = stages(d, wire, t0=t_c)
                hold_s = sum(hold_parts.values())
            ladder += sum(parts.values())
            print("  " + _line(d.name + ("" if t_c is None else " (to its turn)"), parts))
        print(f"  ladder: {ladder:.1f} s")
        wire_s += ladder
        hold = wdir / "hold"
        if (hold / "summary.json").exists():
            hold_parts = stages(hold, wire)
            hold_s = sum(hold_parts.values())
        if hold_parts:
            print("  " + _line("hold", hold_parts))
            wire_s += hold_s
        print(f"  {wire} total: {wire_s:.1f} s")
        total += wire_s
    print(f"total device time: {total:.1f} s ({total / 60:.1f} min)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
