"""``smarig bench``: speed of the whole loop on sim:// and of the plant.

Figures (keys of ``smarig bench --json``):

- ``loop_speedup``: device seconds per wall second of a whole two-wire binary
  run on ``sim://`` in virtual time (plant, emulated firmware, parsing,
  filtering, control, recording to disk). Target >= 300.
- ``frame_p50_ms``, ``frame_p99_ms``: host processing per frame (decoding the
  bytes of one frame + calibration, filters, controller, command, CSV row).
  Target p99 < 1 ms.
- ``plant_speedup``: from :mod:`smarig.plant.bench` (two-wire rig stepped
  from Python at 20 Hz with every sensor read; target 1000).
- ``batch_wire_seconds_per_s``: 1000 wires of the ``lumped`` preset (eq. 6-1,
  one temperature per wire), time loop in the kernel; floor 1e6.
  ``batch_wire_seconds_per_s_<preset>``: the same for each thermal preset
  (``lumped``; ``sma1_nodes``, the node wire with its ends).
  ``batch_wire_seconds_per_s_threads``: the lumped batch on all cores (numba's
  threads over blocks of wires; floor 1e6 on the machine), ``batch_threads`` their
  number.
- ``rig_loop_speedup``: one two-wire ``sma1,sma2`` rig with the time loop in
  the kernel; floor 20,000. ``rig_loop_speedup_lumped`` (two lumped wires) and
  ``rig_loop_speedup_nodes`` (``sma1_nodes,sma2_nodes``) beside it, and
  ``rig_loop_speedup_nodes_graded``: the node wires on the graded mesh of
  ``smarig.plant.bench.GRADED_NODES`` (12 nodes, ``node_grading`` 1.5).
- ``loop_speedup_lumped``, ``loop_speedup_nodes`` and ``loop_ratio_vs_lumped``:
  the whole sim:// loop on two ``lumped`` wires and on the two node wires in
  the same run, and their ratio (floor 0.95: the node wires must not slow the
  loop beyond the scatter).

Wall-clock numbers depend on the machine; the command prints what it measured
on this one. They are not asserted in unit tests.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


class _TimedLink:
    """Wraps a Link, timing the decoding of the bytes it reads."""

    def __init__(self, link: Any) -> None:
        self._link = link
        self.parse_s = 0.0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._link, name)

    def poll(self) -> list:
        port = self._link.port
        data = port.read(max(1, port.in_waiting))
        if data and port.in_waiting:
            data += port.read(port.in_waiting)
        if not data:
            return []
        t0 = time.perf_counter()
        items = self._link.reader.feed(data)
        self.parse_s += time.perf_counter() - t0
        return items


def loop_bench(duration_s: float = 600.0, wires: str = "sma1,sma2") -> dict[str, float]:
    """Run a two-wire binary experiment on sim:// and time it."""
    from smarig.recipe import load_recipe
    from smarig.runner import Runner
    from smarig.transport import open_link

    n = len(wires.split(","))
    data = {
        "mode": "binary",
        "duration_s": duration_s,
        "rig": {"wires": [{"name": f"w{i + 1}", "preset": p} for i, p in enumerate(wires.split(","))]},
        "controller": {"heat_start_s": 5, "heat_s": 3, "period_s": 60,  # within both heat budgets
                       "cycles": max(1, int(duration_s // 60))},
    }
    loaded = load_recipe(None, data=data)
    links: list[_TimedLink] = []

    def opener(url: str, **kw: Any) -> _TimedLink:
        link = _TimedLink(open_link(url, **kw))
        links.append(link)
        return link

    with tempfile.TemporaryDirectory() as tmp:
        runner = Runner(loaded, f"sim://?wires={wires}&seed=1", Path(tmp) / "run",
                        open_link=opener, timing=True, command_line=["smarig", "bench"])
        t0 = time.perf_counter()
        res = runner.run()
        wall = time.perf_counter() - t0
    if res.status != "success":
        raise RuntimeError(f"bench run did not succeed: {res.reason}")
    frames = res.summary["frames"]
    parse_per_frame = links[0].parse_s / max(1, frames)
    host = np.asarray(runner.frame_times) + parse_per_frame
    return {
        "loop_speedup": res.summary["duration_s"] / wall,
        "loop_wires": n,
        "loop_frames": frames,
        "frame_p50_ms": float(np.percentile(host, 50) * 1e3),
        "frame_p99_ms": float(np.percentile(host, 99) * 1e3),
        "parse_us_per_frame": parse_per_frame * 1e6,
    }


def run_all(duration_s: float = 600.0) -> dict[str, Any]:
    out: dict[str, Any] = {}
    out.update(loop_bench(duration_s))
    from smarig.plant import bench as plant_bench

    out["plant_speedup"] = float(plant_bench.plant_speedup())
    out["batch_wire_seconds_per_s"] = float(plant_bench.batch_wire_seconds_per_s(wire="lumped"))
    out["batch_wire_seconds_per_s_lumped"] = out["batch_wire_seconds_per_s"]
    out["batch_wire_seconds_per_s_sma1_nodes"] = float(
        plant_bench.batch_wire_seconds_per_s(wire="sma1_nodes")
    )
    out["batch_wire_seconds_per_s_threads"] = float(plant_bench.batch_wire_seconds_per_s_threads())
    try:
        import numba

        out["batch_threads"] = int(numba.get_num_threads())
    except ImportError:  # the pure-Python plant: one thread
        out["batch_threads"] = 1
    out["rig_loop_speedup"] = float(plant_bench.rig_loop_speedup(("sma1", "sma2")))
    out["rig_loop_speedup_nodes"] = float(
        plant_bench.rig_loop_speedup(("sma1_nodes", "sma2_nodes"))
    )
    out["rig_loop_speedup_nodes_graded"] = float(
        plant_bench.rig_loop_speedup(("sma1_nodes", "sma2_nodes"), **plant_bench.GRADED_NODES)
    )
    out["rig_loop_speedup_lumped"] = float(plant_bench.rig_loop_speedup(("lumped", "lumped")))
    lumped = loop_bench(duration_s, wires="lumped,lumped")
    nodes = loop_bench(duration_s, wires="sma1_nodes,sma2_nodes")
    out["loop_speedup_lumped"] = lumped["loop_speedup"]
    out["loop_speedup_nodes"] = nodes["loop_speedup"]
    out["loop_ratio_vs_lumped"] = nodes["loop_speedup"] / lumped["loop_speedup"]
    return out


# ----------------------------------------------------------------- the other benchmarks

#: Benchmarks inside the package (they run from an installed smarig too): name -> module.
MODULES: dict[str, str] = {"sim": "smarig.sim.bench"}


def scripts_dir() -> Path | None:
    """The source tree's ``benchmarks/`` folder, or None (an installed package has none)."""
    d = Path(__file__).resolve().parents[2] / "benchmarks"
    return d if d.is_dir() and (d.parent / "src" / "smarig").is_dir() else None


def _first_line(source: str) -> str:
    import ast

    doc = ast.get_docstring(ast.parse(source)) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def scripts() -> dict[str, str]:
    """Every benchmark ``smarig bench NAME`` runs: name -> the first line of its docstring.

    The scripts of the source tree's ``benchmarks/`` (by file name, without ``.py``) and
    the package's own benchmark modules (:data:`MODULES`)."""
    import importlib.util

    out: dict[str, str] = {}
    for name, module in MODULES.items():
        spec = importlib.util.find_spec(module)
        origin = spec.origin if spec is not None else None
        out[name] = _first_line(Path(origin).read_text(encoding="utf-8")) if origin else ""
    d = scripts_dir()
    if d is not None:
        for path in sorted(d.glob("*.py")):
            out[path.stem] = _first_line(path.read_text(encoding="utf-8"))
    return out


def run_script(name: str, args: list[str]) -> int:
    """Run benchmark ``name`` (one of :func:`scripts`) with ``args``, in this interpreter,
    from the repository root (a script's relative paths are the repository's); its exit
    status.

    Raises
    ------
    SmarigError
        ``name`` is no benchmark (the message lists them, and says where the scripts
        live when there is no source tree).
    """
    import os
    import subprocess
    import sys

    from smarig.errors import SmarigError

    known = scripts()
    if name not in known:
        d = scripts_dir()
        where = ("" if d is not None else
                 "; the scripts of benchmarks/ come with the source tree, not with an "
                 "installed package: run smarig from a checkout")
        raise SmarigError(f"smarig bench: no benchmark {name!r} (known: {', '.join(known)}{where})")
    src = Path(__file__).resolve().parents[1]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(src), env.get("PYTHONPATH", "")) if p)
    if name in MODULES:
        argv = [sys.executable, "-m", MODULES[name], *args]
        cwd = Path.cwd()
    else:
        d = scripts_dir()
        if d is None:  # scripts() found the name there: only if benchmarks/ vanished since
            raise SmarigError(f"smarig bench: benchmarks/ is gone, {name!r} cannot run")
        argv = [sys.executable, str(d / f"{name}.py"), *args]
        cwd = d.parent
    return subprocess.call(argv, cwd=cwd, env=env)
