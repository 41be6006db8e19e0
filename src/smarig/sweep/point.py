"""One sweep point: simulate it, analyse it as ``smarig analyze`` does, judge its floors.

:func:`execute_point` is the only function a backend worker runs per point
(through :func:`run_batch`). It returns the point's compact record, a
JSON-able dict (docs/sweeps.md, "Records"); nothing of the run stays in memory.

The seam for the in-process fast path
-------------------------------------

How a point is simulated is looked up in :data:`SIM_PATHS` by the task's
``path``. Today there is one entry, ``"port"`` (:func:`simulate_via_port`):
the recipe runs through :class:`smarig.runner.Runner` against a ``sim://`` URL,
exactly as ``smarig run`` does, and the run directory it records is read back
with :func:`smarig.record.read_run`. The in-process fast path (the per-frame
processor driven straight by the compiled plant kernel, without the serial
protocol and the emulated firmware) plugs in as a second entry ``"fast"``
with the same signature ``(loaded, settings, out_dir) -> SimOutcome``: its
:class:`SimOutcome` carries a :class:`smarig.record.RunData` like the port's,
and everything after it here (analysis, baselines, floors, the record) stays
as it is.
"""

from __future__ import annotations

import functools
import logging
import math
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

from smarig.errors import SmarigError
from smarig.sweep.spec import Key, override_text

log = logging.getLogger(__name__)

#: Length of a binary baseline run, s: heating from 5 s, then free cooling to the flat tail.
#: A baseline whose cycle could not be analysed (its tail not flat by then: a warm ambient
#: cools slowly; docs/sweeps.md has an example) runs again twice as long, up to
#: BASELINE_MAX_S.
BASELINE_DURATION_S = 150.0
BASELINE_MAX_S = 600.0
BASELINE_HEAT_START_S = 5.0


@dataclass(frozen=True)
class SimSettings:
    """The simulated rig of one run: ``sim://`` parameters and each wire's preset.

    Attributes
    ----------
    port : dict
        URL parameters (``ambient``, ``seed``, ...), values as given.
    wires : tuple of (str, str, dict)
        Per recipe wire: its name, its preset (``sma1`` or ``file:PATH``) and the
        WireParams fields changed from it.
    """

    port: Mapping[str, Any]
    wires: tuple[tuple[str, str, Mapping[str, Any]], ...]


@dataclass
class SimOutcome:
    """What a simulation path hands back: the recorded run and what the plant did.

    Attributes
    ----------
    run : RunData
        Frames, events, meta and summary, as ``smarig.record.read_run`` gives them.
    summary : dict
        The run's summary (status, reason, frames, duration_s, wall_s, ...).
    url : str
        The rig it ran on (``sim://...``).
    truth : dict
        Per wire, from the plant's ground truth: ``hold_t_max_c`` (hottest while
        held, °C, None if never held) and ``creep_mm`` (most contraction lost
        over one hold, mm).
    """

    run: Any
    summary: dict[str, Any]
    url: str
    truth: dict[str, dict[str, float | None]] = field(default_factory=dict)


class _TruthProbe:
    """Runner observer that follows the plant's truth while a wire is held (sim:// only).

    It opens the runner's link itself (``open_link``) to reach ``link.port.plant``;
    the runner's frames and records are untouched. The truth is read when a hold
    begins and then every ``PERIOD_S`` of device time while it lasts (one truth
    snapshot took 44 µs on the shared machine, of the order of a whole loop frame;
    a held wire's temperature and contraction change over seconds)."""

    PERIOD_S = 0.5

    def __init__(self, wires: Sequence[str]) -> None:
        self.wires = list(wires)
        self.link: Any = None
        self.t_max: list[float | None] = [None] * len(wires)
        self.creep: list[float | None] = [None] * len(wires)
        self._hold: list[tuple[float, float] | None] = [None] * len(wires)  # (max, last)
        self._last_t = -math.inf
        self.open = False  # a hold is being followed (on_frame has work without the truth)
        self._states: Sequence[str] = ()  # the states of the last frame on_frame looked at

    def open_link(self, url: str, **kw: Any) -> Any:
        from smarig.transport import open_link

        self.link = open_link(url, **kw)
        return self.link

    def on_start(self, info: dict[str, Any]) -> None:
        pass

    def _close(self, k: int) -> None:
        h = self._hold[k]
        if h is not None:
            lost = h[0] - h[1]
            self.creep[k] = lost if self.creep[k] is None else max(self.creep[k] or 0.0, lost)
            self._hold[k] = None

    def wants_truth(self, states: Sequence[str], t_s: float) -> bool:
        """Whether :meth:`on_frame` reads the plant's truth for a frame of these states."""
        states = states[: len(self.wires)]
        if "holding" not in states:
            return False
        if t_s - self._last_t >= self.PERIOD_S:
            return True
        hold = self._hold
        for k, s in enumerate(states):  # a hold begins
            if s == "holding" and hold[k] is None:
                return True
        return False

    def on_frame(self, snap: Any, want: bool | None = None) -> None:
        """``want``: :meth:`wants_truth` of this frame, when the caller has it already."""
        states = snap.states[: len(self.wires)]
        if want is None:
            want = self.wants_truth(states, snap.t_s)
        if not want and states == self._states:
            return  # the same states as the last frame: nothing to close
        self._states = states
        hold = self._hold
        for k, s in enumerate(states):
            if s != "holding" and hold[k] is not None:
                self._close(k)
        if not want:
            self.open = hold.count(None) != len(hold)  # any hold followed
            return
        plant = getattr(getattr(self.link, "port", None), "plant", None)
        if plant is None:
            return
        self._last_t = snap.t_s
        tr = plant.truth()
        for k, s in enumerate(states):
            if s == "holding":
                t, c = float(tr.temperature_c[k]), float(tr.contraction_mm[k])
                self.t_max[k] = t if self.t_max[k] is None else max(self.t_max[k] or t, t)
                h = self._hold[k]
                self._hold[k] = (c, c) if h is None else (max(h[0], c), c)
        self.open = any(h is not None for h in self._hold)

    def on_end(self, summary: dict[str, Any]) -> None:
        for k in range(len(self._hold)):
            self._close(k)

    def truth(self) -> dict[str, dict[str, float | None]]:
        return {
            w: {
                "hold_t_max_c": None if self.t_max[k] is None else round(self.t_max[k] or 0.0, 3),
                "creep_mm": None if self.creep[k] is None else round(self.creep[k] or 0.0, 4),
            }
            for k, w in enumerate(self.wires)
        }


def sim_url(settings: SimSettings, preset_dir: Path) -> str:
    """The ``sim://`` URL of ``settings``; changed wires get a preset file in ``preset_dir``."""
    import yaml

    from smarig.plant import preset, wire_to_dict

    names = []
    for wire, base, changes in settings.wires:
        if not changes:
            names.append(base)
            continue
        params = preset(base, **dict(changes))
        preset_dir.mkdir(parents=True, exist_ok=True)
        path = preset_dir / f"{wire}.yaml"
        path.write_text(yaml.safe_dump(wire_to_dict(params), sort_keys=False), encoding="utf-8")
        names.append(f"file:{path}")
    query = {"wires": ",".join(names)}
    query.update({k: _url_value(v) for k, v in settings.port.items()})
    return "sim://?" + urlencode(query, safe=",:/")


def _url_value(v: Any) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float) and v.is_integer():
        return f"{v:g}"
    return str(v)


def simulate_via_port(loaded: Any, settings: SimSettings, out_dir: Path) -> SimOutcome:
    """Run ``loaded`` on ``sim://`` through the runner, as ``smarig run`` does; read it back."""
    from smarig.record import read_run
    from smarig.runner import Runner

    url = sim_url(settings, out_dir / "presets")
    run_dir = out_dir / "run"
    probe = _TruthProbe(loaded.recipe.wire_names())
    runner = Runner(loaded, url, run_dir, observer=probe, open_link=probe.open_link,
                    command_line=["smarig", "sweep", f"--port={url}"])
    result = runner.run()
    return SimOutcome(read_run(run_dir), dict(result.summary), runner.port_url, probe.truth())


def _simulate_fast(
    loaded: Any, settings: SimSettings, out_dir: Path, record: bool = True
) -> SimOutcome:
    """The in-process fast path (:mod:`smarig.sweep.fast`; ``record=False`` keeps the run
    in memory); a rig it does not cover (legacy firmware, real time, a vanishing port)
    runs through the port instead."""
    from smarig.sweep.fast import covers, simulate_fast

    if not covers(settings):
        log.info("fast path: %s not covered, running through sim://", dict(settings.port))
        return simulate_via_port(loaded, settings, out_dir)
    out: SimOutcome = simulate_fast(loaded, settings, out_dir, record=record)
    return out


#: How a point can be simulated (module docstring: the seam of the fast path).
SIM_PATHS: dict[str, Callable[[Any, SimSettings, Path], SimOutcome]] = {
    "port": simulate_via_port,
    "fast": _simulate_fast,
}


@dataclass(frozen=True)
class PointTask:
    """Everything a worker needs for one point (picklable; no open files).

    Attributes
    ----------
    point : int
        Point id.
    values : dict
        Key name -> value (``seed`` included).
    keys : tuple of Key
    recipe_path : str
        The recipe file (for error messages and run.yaml).
    recipe_data : dict
        The merged recipe (includes applied), so workers need not read it.
    mode : str
    path : str
        Key of :data:`SIM_PATHS`.
    baseline : bool
        Run the mode's baselines (PRFC: binary per wire; PRDFC: displacement PI).
    keep_dir : str or None
        Keep the point's run directories here (else a temporary directory).
    """

    point: int
    values: Mapping[str, Any]
    keys: tuple[Key, ...]
    recipe_path: str
    recipe_data: Mapping[str, Any]
    mode: str
    path: str = "port"
    baseline: bool = True
    keep_dir: str | None = None


def point_setup(task: PointTask) -> tuple[Any, SimSettings]:
    """The point's validated recipe (its recipe keys applied) and its rig settings.

    Raises
    ------
    RecipeError, PlantError, UrlError
        A value the recipe, the plant or the URL grammar refuses.
    """
    from smarig.recipe import load_recipe
    from smarig.sim.protocol_sim import ACCEPTED
    from smarig.sim.url import parse_query

    overrides = [override_text(k.name, task.values[k.name]) for k in task.keys if k.kind == "recipe"]
    loaded = load_recipe(task.recipe_path, mode=task.mode, overrides=overrides,
                         data=dict(task.recipe_data))
    port: dict[str, Any] = {k.name: task.values[k.name] for k in task.keys if k.kind == "port"}
    if "ambient" not in port and loaded.recipe.rig.ambient_c is not None:
        port["ambient"] = loaded.recipe.rig.ambient_c
    changes: dict[str, dict[str, Any]] = {}
    for k in task.keys:
        if k.kind == "wire":
            changes.setdefault(k.wire, {})[k.field] = task.values[k.name]
    wires = tuple(
        (w.name, w.preset or w.name, changes.get(w.name, {})) for w in loaded.recipe.rig.wires
    )
    settings = SimSettings(port, wires)
    # the URL grammar checks the port values here, before any run
    parse_query("sim://?" + urlencode({k: _url_value(v) for k, v in port.items()}), "sim",
                ACCEPTED)
    from smarig.plant import preset

    for _, base, ch in wires:
        if ch:
            preset(base, **ch)  # PlantError names the field and the constraint
    return loaded, settings


def _wire_af_c(settings: SimSettings) -> dict[str, float]:
    from smarig.plant import preset

    return {w: float(preset(base, **dict(ch)).af_c) for w, base, ch in settings.wires}


def _analyze(outcome: SimOutcome, rel: str) -> dict[str, Any]:
    from smarig.analysis.runs import analyze_run

    try:
        doc = analyze_run(outcome.run)
    except SmarigError as exc:
        doc = {"mode": outcome.run.mode, "status": outcome.summary.get("status", "incomplete"),
               "cycles": [], "skipped": [], "tracking": {}, "error": str(exc)}
    doc["run"] = rel
    return doc


def _event_counts(run: Any, wires: Sequence[str]) -> dict[str, dict[str, int]]:
    out: dict[str, dict[str, int]] = {w: {} for w in wires}
    for e in run.events:
        w = e.get("wire") or ""
        if w in out:
            out[w][e["kind"]] = out[w].get(e["kind"], 0) + 1
    return out


def _baseline_recipes(loaded: Any) -> dict[str, dict[str, Any]]:
    """The mode's baselines at the point's settings: name -> merged recipe data (docs/sweeps.md)."""
    data = loaded.data
    common = {k: data[k] for k in ("rig", "calibration", "filter", "interlocks") if k in data}
    if loaded.mode == "prfc":
        heating = loaded.controller.heating
        out = {}
        for w in loaded.recipe.wire_names():
            hs = heating.heat_s_of(w)
            if not math.isfinite(hs):
                raise SmarigError(
                    f"prfc baseline of {w}: the recipe has no heating time for it "
                    "(controller.heating.heat_s or heat_s_per_wire): binary control needs one"
                )
            out[f"binary_{w}"] = {
                **common, "mode": "binary", "duration_s": BASELINE_DURATION_S,
                "description": f"sweep baseline: binary heating of {w} for {hs:g} s",
                "controller": {"heat_start_s": BASELINE_HEAT_START_S, "heat_s": hs,
                               "volts": heating.volts, "wires": [w]},
            }
        return out
    if loaded.mode == "prdfc":
        c = data.get("controller", {})
        ctl = {k: c[k] for k in ("reference", "gains", "cool_s") if k in c}
        return {"displacement": {**common, "mode": "displacement",
                                 "duration_s": data.get("duration_s", loaded.recipe.duration_s),
                                 "description": "sweep baseline: traditional displacement PI",
                                 "controller": ctl}}
    return {}


def execute_point(task: PointTask) -> dict[str, Any]:
    """Simulate, analyse and judge one point; its compact record (docs/sweeps.md).

    A point whose values the recipe, plant or URL refuse gets ``status`` ``error``
    and the message in ``reason``; it never raises for that. A run stopped by
    Ctrl-C comes back with ``status`` ``aborted`` (the sweep does not keep it).
    """
    from smarig.analysis.floors import prdfc_floors, prfc_floors
    from smarig.recipe import load_recipe

    t0 = time.perf_counter()
    rec: dict[str, Any] = {"point": task.point, "values": dict(task.values), "path": task.path,
                           "mode": task.mode}
    try:
        sim = SIM_PATHS[task.path]
        if task.path == "fast" and task.keep_dir is None:
            # runs not kept: the fast path keeps them in memory (no CSV round trip)
            sim = functools.partial(_simulate_fast, record=False)
    except KeyError:
        raise SmarigError(
            f"sweep point {task.point}: no simulation path {task.path!r}; "
            f"expected one of {', '.join(SIM_PATHS)}"
        ) from None
    tmp = None
    if task.keep_dir is not None:
        work = Path(task.keep_dir)
        if work.exists():
            shutil.rmtree(work)  # a point interrupted before its record was kept
        work.mkdir(parents=True)
    else:
        tmp = tempfile.mkdtemp(prefix=f"smarig-sweep-{task.point}-")
        work = Path(tmp)
    rel = f"runs/{task.point:06d}" if task.keep_dir is not None else ""
    try:
        try:
            loaded, settings = point_setup(task)
            base_recipes = _baseline_recipes(loaded) if task.baseline else {}
        except SmarigError as exc:
            rec.update(status="error", reason=str(exc), wall_s=round(time.perf_counter() - t0, 3))
            return rec
        out = sim(loaded, settings, work / "main")
        s = out.summary
        rec.update(status=s.get("status"), reason=s.get("reason"), port=out.url,
                   frames=s.get("frames"), duration_s=s.get("duration_s"),
                   interlock=s.get("interlock"))
        if s.get("status") == "aborted":
            return rec
        rec["analyze"] = _analyze(out, f"{rel}/main/run" if rel else "")
        af = _wire_af_c(settings)
        wires = loaded.recipe.wire_names()
        events = _event_counts(out.run, wires)
        rec["diag"] = {"interlock": s.get("interlock"), "wires": {
            w: {"events": events[w], "af_c": af.get(w), **out.truth.get(w, {})} for w in wires}}
        del out  # the frames go now: only the record travels back
        baselines: dict[str, dict[str, Any]] = {}
        for name, data in base_recipes.items():
            sub = name
            while True:
                bl = load_recipe(task.recipe_path, mode=data["mode"], data=data)
                b = sim(bl, settings, work / sub)
                doc = _analyze(b, f"{rel}/{sub}/run" if rel else "")
                baselines[name] = {"status": b.summary.get("status"),
                                   "reason": b.summary.get("reason"), "analyze": doc,
                                   "duration_s": data["duration_s"]}
                if b.summary.get("status") == "aborted":
                    rec["status"] = "aborted"
                    return rec
                longer = 2 * float(data["duration_s"])
                if data["mode"] != "binary" or doc["cycles"] or longer > BASELINE_MAX_S:
                    break
                data = {**data, "duration_s": longer}
                sub = f"{name}_{longer:g}s"
        rec["baselines"] = baselines
        if task.mode == "prfc" and task.baseline:
            per = {n[len("binary_"):]: b["analyze"] for n, b in baselines.items()}
            rec["floors"] = prfc_floors(rec["analyze"], per, rec["diag"])
        elif task.mode == "prdfc" and task.baseline:
            rec["floors"] = prdfc_floors(rec["analyze"], baselines["displacement"]["analyze"],
                                         rec["diag"])
        rec["wall_s"] = round(time.perf_counter() - t0, 3)
        return rec
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def run_batch(tasks: Sequence[PointTask]) -> list[dict[str, Any]]:
    """Records of a batch of points, one after the other (what a backend task runs).

    In a worker process the per-run warnings of smarig (the analysis' notes on
    each run) are not printed: thousands of runs would drown the sweep's own
    lines; what matters of them is in the records (``skipped``, ``reason``)."""
    import multiprocessing

    if multiprocessing.parent_process() is not None:
        logging.getLogger("smarig").setLevel(logging.ERROR)
    return [execute_point(t) for t in tasks]
