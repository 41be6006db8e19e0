"""``smarig commission``: from new wires to a rig fragment, through the ordinary runner.

Per wire, one at a time (the others stay cold):

1. checks before any heat (:mod:`smarig.commission.checks`), on a short run with
   every duty 0;
2. the pulse ladder (:mod:`smarig.commission.ladder`), each pulse a ``pulse``
   run that ends at the wire's flat tail, never longer than
   :func:`ladder_budget_s`;
3. phase resistances of the chosen pulse by ``smarig identify``'s code;
4. the hold duty from a ``hold_scan`` run: the scan's estimate, checked in PRFC's
   first hold (60 s) from the top of the wire's stroke (re-heated there, not cooled
   and heated from cold) and raised 5 % at a time until the wire holds (a try that
   falls far short skips the rungs the scan's creep line says would drift too,
   :class:`smarig.commission.controllers.CheckRules`);

then the wire's section is merged into the rig fragment (the file is written
after every wire, so an interrupted commissioning keeps its finished wires).
Every heating run waits for the rig to be at rest before it heats
(:class:`smarig.commission.controllers.TailRules` ``idle_s``); every run ends with
the heated wire cooled to its flat tail, except the last wire's hold, which ends at
its release (heaters off; nothing is measured after it).

Every run lives in the work directory (``WORK/<wire>/pulse-3.0s``,
``WORK/<wire>/hold``); a run that finished successfully is read back instead of
repeated, so the same command after a Ctrl-C continues where it stopped. An
interrupted or failed run is kept, renamed ``...-aborted-N`` (``-failed-N``).
"""

from __future__ import annotations

import copy
import datetime as _dt
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import smarig.commission.modes  # noqa: F401  (registers the pulse and hold_scan modes)
from smarig import __version__
from smarig.analysis.identify import IdentifiedPhase, identify_run
from smarig.commission.checks import check_rig, displacement_alive, load_zero_n
from smarig.commission.ladder import LadderRules, PulseResult, decide, planned_pulses
from smarig.errors import AnalysisError, DeviceError, RecipeError, SmarigError
from smarig.recipe import LoadedRecipe, load_recipe
from smarig.recipe.rigfile import merge_wire_sections, phase_dict, read_fragment, write_fragment
from smarig.record import RunData, read_run
from smarig.runner import Runner, StopFlag

log = logging.getLogger(__name__)


class CommissionError(SmarigError):
    """Commissioning stopped: a check failed, the budget was reached, or a step failed."""


class Interrupted(SmarigError):
    """The operator stopped commissioning; heaters off, finished runs kept."""


def ladder_budget_s(loaded: LoadedRecipe, wire: str) -> float:
    """Longest heating the ladder may give ``wire`` at full voltage, s.

    The smallest of the wire's heat budget (the longest full-power pulse from
    ambient that keeps the supervisor's estimate under its limit,
    :func:`smarig.runner.interlocks.heat_limits`), the PRFC safety cut
    ``controller.heating.max_heat_s`` (its per-wire entry, if any) when the recipe
    is a PRFC recipe, and ``interlocks.max_full_power_s``. Every ladder pulse lies
    strictly below it (a PRFC recipe refuses a heating time at its limit).
    """
    from smarig.runner.interlocks import heat_limits

    limits = [float(loaded.recipe.interlocks.max_full_power_s)]
    heating = getattr(loaded.controller, "heating", None)
    if heating is not None and hasattr(heating, "max_heat_s_of"):
        limits.append(float(heating.max_heat_s_of(wire)))
    names = [w.name for w in loaded.recipe.rig.wires]
    if wire in names:
        budget = heat_limits(loaded.recipe)[names.index(wire)]
        if budget is not None:
            # the supervisor trips one sample before its estimate reaches the limit,
            # and the estimate starts a little warm (measurement pulses before the
            # heating): keep two samples clear of it
            limits.append(float(budget.max_full_s) - 2.0 / loaded.recipe.rig.sample_rate_hz)
    return min(limits)


@dataclass
class WireOutcome:
    wire: str
    pulses: list[tuple[PulseResult, Path]] = field(default_factory=list)
    chosen: PulseResult | None = None
    phase: IdentifiedPhase | None = None
    hold_run: Path | None = None
    hold_duty: float = math.nan
    catch_duty: float = math.nan
    scan_duty: float = math.nan
    scan_steps: list[dict] = field(default_factory=list)
    checks: list[dict] = field(default_factory=list)
    section: dict[str, Any] = field(default_factory=dict)
    device_s: float = 0.0
    new_device_s: float = 0.0


@dataclass
class CommissionResult:
    out: Path
    wires: list[WireOutcome]
    changes: list[str]
    device_s: float
    new_device_s: float
    report: Path | None = None
    fitted: dict[str, Path] = field(default_factory=dict)


Progress = Callable[[str], None]


def _stroke(run: RunData, wire: str, until: float = math.inf) -> float:
    """Peak displacement over the 3 s before heating on, mm (the pulse's heat_on event),
    up to ``until`` (a pulse that ran on into the hold scan: its turn)."""
    t, d = run.t, run.col("disp_mm")
    ons = [float(e["t_s"]) for e in run.events if e["wire"] == wire and e["kind"] == "heat_on"]
    t_on = ons[0] if ons else 0.0
    pre = (t >= t_on - 3.0) & (t < t_on)
    base = float(np.mean(d[pre])) if np.any(pre) else float(d[0])
    return float(np.max(d[(t >= t_on) & (t <= until)]) - base)


def _interval(grid: np.ndarray, mask: list[bool]) -> tuple[float, float]:
    """The one interval of ``grid`` where ``mask`` holds, (lo, hi) rounded to 0.1 um
    inwards; (inf, -inf) when it holds nowhere or not on one interval."""
    idx = [i for i, m in enumerate(mask) if m]
    if not idx or idx[-1] - idx[0] + 1 != len(idx):
        return (math.inf, -math.inf)
    return (math.ceil(float(grid[idx[0]]) * 1e4) / 1e4, math.floor(float(grid[idx[-1]]) * 1e4) / 1e4)


def _continued_at(run: RunData) -> float | None:
    """When a ladder pulse ran on into the hold scan (its ``continue`` event), else None."""
    ts = [float(e["t_s"]) for e in run.events if e["kind"] == "continue"]
    return ts[0] if ts else None


def _finished(run_dir: Path) -> RunData | None:
    """The run at ``run_dir`` if it finished successfully, else None (a partial run is
    renamed aside, never deleted)."""
    if not run_dir.exists():
        return None
    try:
        run = read_run(run_dir)
        status = str(run.summary.get("status") or "unfinished")
    except (SmarigError, OSError, ValueError):
        run, status = None, "unreadable"
    if status == "success":
        return run
    k = 1
    while run_dir.with_name(f"{run_dir.name}-{status}-{k}").exists():
        k += 1
    run_dir.rename(run_dir.with_name(f"{run_dir.name}-{status}-{k}"))
    return None


class Commissioner:
    """Drives the commissioning of some wires of one rig on one port.

    Parameters
    ----------
    port : str
        Any port URL ``smarig run`` takes.
    rig : LoadedRecipe
        The recipe whose rig (wires, shunts, calibration, filter, interlocks) is
        commissioned and whose limits give the heat budget (configs/prfc.yaml).
    wires : list of str
    work_dir : Path
        Where every run is recorded (and found again on resume).
    out : Path
        The rig fragment, created or merged into.
    ladder : LadderRules or None
        The pulse ladder's rules (default :class:`LadderRules`).
    stop : StopFlag or None
        Set to stop between and inside runs (Ctrl-C).
    progress : callable
        ``progress(line)`` for the operator's progress lines.
    observer_factory : callable or None
        ``observer_factory(label)``: a live view for each run.
    budget : callable
        ``budget(rig, wire)``: the longest full-power pulse the ladder may use, s.
    command : str
        The command recorded in each run's run.yaml.
    """

    #: when each pulse (and the hold run's first heating) starts in its run, s
    HEAT_START_S = 5.0
    #: the cooling to the flat tail that ends every pulse run (controllers.TailRules):
    #: within 0.01 mm over 5 s, as the analysis wants a pulse's tail (back below 5 % of
    #: the peak too); the hold run's over 3 s (nothing reads its tail)
    TAIL: dict[str, Any] = {"max_cool_s": 150.0}
    HOLD_TAIL: dict[str, Any] = {"flat_s": 3.0}
    #: the hold scan (controllers.ScanRules). Its estimate moves by several per cent
    #: with the noise (the unlike wire's read 20.70 or 22.24 counts as its heating began
    #: 5 or 3 s into the run, and PRFC's latency after release went over its 4 s floor
    #: at the higher duty), so it is left as it was; floor_at_held stays off likewise
    SCAN: dict[str, Any] = {}
    #: let the ladder's last pulse run on into the hold scan (_continuation)
    CONTINUE = True
    #: the commissioning's last run (the last wire's hold) cools to the flat tail after its
    #: release too (False: it ends at the release, heaters off; nothing is measured after
    #: it, and every heating run starts only once the displacement is at rest, TailRules idle_s)
    COOL_LAST = False
    #: rough device time of a hold scan run with its check, s (progress estimate only)
    HOLD_S = 240.0
    #: the hold check after the scan (controller.check of the hold_scan run; keep_factor
    #: comes from the recipe's controller.hold.keep_factor): PRFC's 60 s hold floor is
    #: 0.03 mm of drift (docs/prfc.md); a duty is accepted when the displacement's 1 s
    #: mean stays within a third of that, else raised 5 % (with half, duties that held
    #: 0.013 and 0.006 mm here drifted 0.024 and 0.029 mm, raw range, in PRFC's 60 s
    #: holds on sim://, docs/operating.md); a try heading for twice that by 60 s ends early
    CHECK: dict[str, Any] = {"hold_s": 60.0, "mean_s": 1.0, "max_drift_mm": 0.010,
                             "raise_fraction": 0.05, "max_tries": 6, "early_factor": 2.0}

    def __init__(self, port: str, rig: LoadedRecipe, wires: list[str], work_dir: Path,
                 out: Path, *, ladder: LadderRules | None = None, stop: StopFlag | None = None,
                 progress: Progress = print, observer_factory: Callable[[str], Any] | None = None,
                 budget: Callable[[LoadedRecipe, str], float] = ladder_budget_s,
                 command: str = "smarig commission") -> None:
        names = rig.recipe.wire_names()
        unknown = [w for w in wires if w not in names]
        if unknown:
            raise RecipeError(f"--wires: no wire named {', '.join(unknown)} in the rig "
                                  f"(rig.wires has {', '.join(names)})")
        self.port, self.rig, self.wires = port, rig, list(wires)
        self.work, self.out = Path(work_dir), Path(out)
        self.ladder, self.progress = ladder or LadderRules(), progress
        self.stop = stop or StopFlag()
        self.observer_factory = observer_factory
        self.budget = budget
        self.command = command
        self._device_s = 0.0
        self._new_device_s = 0.0
        self._pulse_s: list[float] = []  # device time of each ladder pulse, s
        # a wire's ladder pulse that ran on into its hold scan, and the heating time it held for
        self._held: dict[str, tuple[Path, float]] = {}

    # ----------------------------------------------------------------- runs
    def _base(self, mode: str, duration_s: float, controller: dict[str, Any]) -> dict[str, Any]:
        data = copy.deepcopy(self.rig.data)
        for key in ("controller", "commissioned", "include", "description"):
            data.pop(key, None)
        data.update(mode=mode, duration_s=duration_s, controller=controller,
                    description=f"smarig commission: {mode}")
        return data

    def _run(self, run_dir: Path, mode: str, duration_s: float, controller: dict[str, Any],
             label: str) -> RunData:
        found = _finished(run_dir)
        if found is not None:
            self._device_s += float(found.summary.get("duration_s", 0.0))
            return found
        run_dir.parent.mkdir(parents=True, exist_ok=True)
        loaded = load_recipe(None, mode=mode, data=self._base(mode, duration_s, controller))
        obs = self.observer_factory(label) if self.observer_factory else None
        res = Runner(loaded, self.port, run_dir, observer=obs, stop=self.stop,
                     command_line=[*self.command.split(), f"({label})"]).run()
        if obs is not None and hasattr(obs, "close"):
            obs.close()
        d = float(res.summary.get("duration_s", 0.0))
        self._device_s += d
        self._new_device_s += d
        if res.status == "aborted":
            raise Interrupted(f"{label}: {res.reason}; heaters off, finished runs kept in "
                              f"{self.work}: run the same command again to continue")
        if res.status != "success" and not res.summary.get("frames"):
            raise DeviceError(f"{label}: {res.reason}")  # the port or the device, not the wire
        if res.status != "success":
            raise CommissionError(f"{label}: run failed ({res.reason}); heaters off; "
                                  f"record: {run_dir}")
        return read_run(run_dir)

    # ----------------------------------------------------------------- steps
    def checks(self) -> RunData:
        run_dir = self.work / "checks"
        if run_dir.exists():  # checks are repeated every time: the rig may have changed
            k = 1
            while (self.work / f"checks-{k}").exists():
                k += 1
            run_dir.rename(self.work / f"checks-{k}")
        # shorter than the resistance interlock's window, so a resistance out of range is
        # diagnosed by check_rig (naming the shunt and taps) rather than tripping it
        dur = max(0.6, min(3.0, 0.8 * self.rig.recipe.interlocks.r_out_of_range_s))
        run = self._run(run_dir, "binary", dur, {"wires": [], "heat_s": 0.1}, "checks")
        return run

    def _continuation(self, wire: str, results: list[PulseResult], heat_s: float,
                      budget: float, dirs: dict[float, Path]) -> dict[str, Any] | None:
        """How pulse ``heat_s`` may run on into the hold scan.

        Worked out on the ladder's rules before the pulse: the strokes after which the
        ladder is done whatever identify says of this pulse (``stroke_mm``), and those
        after which it is done only if identify refuses it as a major loop
        (``short_mm``), both with one heating time already run and identified. The
        pulse's run goes on from its turn into the hold scan if its stroke lies in the
        first range, or in the second and identify's heating test (too short a pulse,
        overheated, no transformation: :func:`smarig.analysis.identify.heating_corners`)
        refuses it, instead of cooling to its tail and heating the wire again from cold.
        """
        if not self.CONTINUE or not results:
            return None
        full = max(r.stroke_mm for r in results)
        grid = np.linspace(0.0, 2.0 * max(full, 0.1), 801)
        either: list[bool] = []
        if_short: list[bool] = []
        chosen: set[float] = set()
        for st in grid:
            major, minor = (decide([*results, PulseResult(heat_s, float(st), m)], budget,
                                   self.ladder) for m in (True, False))
            done_minor = minor.kind == "done" and minor.heat_s != heat_s
            both = done_minor and major.kind == "done" and major.heat_s == minor.heat_s
            either.append(both)
            if_short.append(done_minor and not both)
            if done_minor:
                chosen.add(minor.heat_s)
        ranges = [_interval(grid, either), _interval(grid, if_short)]
        if len(chosen) != 1 or all(lo > hi for lo, hi in ranges):
            return None
        c = chosen.pop()
        try:
            (ph,) = identify_run(read_run(dirs[c]), wires=[wire])
        except (AnalysisError, KeyError):
            return None
        return {"chosen_s": c, "phase": ph, "stroke_mm": ranges[0], "short_mm": ranges[1]}

    def _hold_ctrl(self, wire: str, heat_s: float, ph: IdentifiedPhase) -> dict[str, Any]:
        keep = float(getattr(getattr(self.rig.controller, "hold", None), "keep_factor", 1.0))
        return {"wire": wire, "heat_s": heat_s, "phase_resistances": {
            "r_mf_ohm": ph.r_mf_ohm, "r_as_ohm": ph.r_as_ohm, "r_af_ohm": ph.r_af_ohm,
            "r_ms_ohm": ph.r_ms_ohm, "stroke_mm": ph.stroke_mm},
            "check": {**self.CHECK, "keep_factor": keep}, "tail": {**self.TAIL, **self.HOLD_TAIL},
            "scan": dict(self.SCAN),
            # the last wire's hold ends at its release: no run follows that needs the rig idle
            "cool_after": not (self.COOL_LAST is False and wire == self.wires[-1])}

    def _pulse(self, wire: str, heat_s: float, n: int, of: int, so_far: str,
               cont: dict[str, Any] | None = None) -> tuple[PulseResult, Path]:
        run_dir = self.work / wire / f"pulse-{heat_s:04.1f}s"
        label = f"{wire} pulse {n} of ~{of} ({heat_s:g} s)"
        fresh = not run_dir.exists()
        tail = dict(self.TAIL)
        if cont is None:
            if fresh:
                self.progress(f"{label} at 5 V{so_far}")
            run = self._run(run_dir, "pulse", self.HEAT_START_S + heat_s + tail["max_cool_s"] + 1.0,
                            {"wire": wire, "heat_s": heat_s, "heat_start_s": self.HEAT_START_S,
                             "tail": tail}, label)
        else:
            if fresh:
                ways = [f"{lo:.3f} .. {hi:.3f} mm" for lo, hi in [cont["stroke_mm"]] if lo <= hi]
                ways += [f"{lo:.3f} .. {hi:.3f} mm if it is not a major loop"
                         for lo, hi in [cont["short_mm"]] if lo <= hi]
                self.progress(f"{label} at 5 V{so_far}; with a stroke of {' or '.join(ways)} "
                              f"the heating time is {cont['chosen_s']:g} s and the run goes on "
                              "into the hold scan")
            ctrl = self._hold_ctrl(wire, cont["chosen_s"], cont["phase"])
            ctrl.update(pulse_s=heat_s, tail=tail, scan={**ctrl["scan"], "start_s": self.HEAT_START_S})
            for key, got in (("continue_stroke_mm", cont["stroke_mm"]),
                             ("continue_if_short_mm", cont["short_mm"])):
                if got[0] <= got[1]:
                    ctrl[key] = list(got)
            run = self._run(run_dir, "hold_scan", 900.0, ctrl, label)
        if any(e["kind"] == "not_idle" for e in run.events):
            raise CommissionError(f"{label}: the displacement did not come to rest within "
                                  f"{tail['max_cool_s']:g} s before heating (a wire still "
                                  f"returning from an earlier run?); heaters off; record: {run_dir}")
        if any(e["kind"] == "cool_timeout" for e in run.events):
            raise CommissionError(f"{label}: the wire did not cool to a flat displacement "
                                  f"within {tail['max_cool_s']:g} s of heating off; record: {run_dir}")
        t_cont = _continued_at(run)
        if t_cont is not None:
            # the ladder is done whatever identify would say of this pulse (_continuation)
            stroke = _stroke(run, wire, until=t_cont)
            why = next(e["detail"] for e in run.events if e["kind"] == "continue")
            major = False
            note = (why.split("identify refuses it: ", 1)[1].rsplit("; on into", 1)[0]
                    if "identify refuses it: " in why else "held on into the hold scan")
            self._held[wire] = (run_dir, float(cont["chosen_s"]) if cont else math.nan)
        else:
            self._pulse_s.append(float(run.summary.get("duration_s", 0.0)))
            stroke = _stroke(run, wire)
            try:
                identify_run(run, wires=[wire])
                major, note = True, ""
            except AnalysisError as exc:
                major, note = False, str(exc).split(": ", 3)[-1]
        r = PulseResult(heat_s, stroke, major, note)
        self.progress(f"{label}: stroke {stroke:.3f} mm" + (
            " (on into the hold scan)" if t_cont is not None else
            "" if major else " (not a major loop: " + note.split(":")[0] + ")"))
        alive = displacement_alive(run, wire)
        if alive:
            raise CommissionError(f"{wire}: {alive}; record: {run_dir}")
        return r, run_dir

    def ladder_of(self, wire: str, out: WireOutcome) -> None:
        budget = self.budget(self.rig, wire)
        self.progress(f"{wire}: pulse ladder at 5 V, heat budget {budget:g} s")
        results: list[PulseResult] = []
        dirs: dict[float, Path] = {}
        while True:
            dec = decide(results, budget, self.ladder)
            if dec.kind == "next":
                of = max(planned_pulses(results, budget, self.ladder), len(results) + 1)
                so_far = (", stroke so far " + ", ".join(
                    f"{r.heat_s:g} s {r.stroke_mm:.3f} mm" for r in sorted(results, key=lambda r: r.heat_s))
                    if results else "")
                mean = sum(self._pulse_s) / len(self._pulse_s) if self._pulse_s else 60.0
                left = mean * (of - len(results)) + self.HOLD_S
                so_far += f"; about {left / 60:.1f} min of rig time left for {wire}"
                cont = self._continuation(wire, results, dec.heat_s, budget, dirs)
                r, d = self._pulse(wire, dec.heat_s, len(results) + 1, of, so_far, cont)
                results.append(r)
                dirs[r.heat_s] = d
                continue
            if dec.kind in ("budget", "failed"):
                out.pulses = [(r, dirs[r.heat_s]) for r in results]
                raise CommissionError(f"{wire}: {dec.why}")
            out.pulses = [(r, dirs[r.heat_s]) for r in sorted(results, key=lambda r: r.heat_s)]
            out.chosen = next(r for r in results if r.heat_s == dec.heat_s)
            self.progress(f"{wire}: heating time {dec.heat_s:g} s ({dec.why})")
            return

    def identify(self, wire: str, out: WireOutcome) -> None:
        assert out.chosen is not None
        run = read_run(dict((r.heat_s, d) for r, d in out.pulses)[out.chosen.heat_s])
        (ph,) = identify_run(run, wires=[wire])
        out.phase = ph
        self.progress(f"{wire}: R_mf {ph.r_mf_ohm:.4f}  R_as {ph.r_as_ohm:.4f}  R_af "
                      f"{ph.r_af_ohm:.4f}  R_ms {ph.r_ms_ohm:.4f} ohm  stroke {ph.stroke_mm:.3f} mm")

    def hold(self, wire: str, out: WireOutcome) -> None:
        assert out.phase is not None and out.chosen is not None
        ph = out.phase
        keep = float(getattr(getattr(self.rig.controller, "hold", None), "keep_factor", 1.0))
        held = self._held.get(wire)
        if held is not None and held[1] == out.chosen.heat_s:  # the last pulse ran on into it
            run_dir = held[0]
            run = read_run(run_dir)
        else:
            run_dir = self.work / wire / "hold"
            if not run_dir.exists():
                self.progress(f"{wire}: hold scan at R_ms {ph.r_ms_ohm:.4f} ohm, then its check "
                              f"in a {self.CHECK.get('hold_s', 60.0):g} s PRFC hold (about "
                              f"{self.HOLD_S / 60:.1f} min of rig time)")
            run = self._run(run_dir, "hold_scan", 900.0,
                            self._hold_ctrl(wire, out.chosen.heat_s, ph),
                            f"{wire} hold scan and check")
        end = [e for e in run.events if e["kind"] == "release"]
        steps = [e for e in run.events if e["kind"] == "scan_step"]
        start = [e for e in run.events if e["kind"] == "scan_start"]
        scan_end = [e for e in run.events if e["kind"] == "scan_end"]
        out.hold_run = run_dir
        out.scan_steps = [{"t_s": float(e["t_s"]), "detail": e["detail"]} for e in steps]
        out.checks = [{"t_s": float(e["t_s"]), "detail": e["detail"]}
                      for e in run.events if e["kind"] == "hold_check"]
        if any(e["kind"] == "not_idle" for e in run.events):
            raise CommissionError(f"{wire}: the displacement did not come to rest before the "
                                  f"hold scan's heating (a wire still returning from an earlier "
                                  f"run?); heaters off; record: {run_dir}")
        if run.summary.get("reason", "").find("scanned") < 0:
            why = end[-1]["detail"] if end else run.summary.get("reason", "")
            raise CommissionError(f"{wire}: hold scan found no holding duty: {why}; record: {run_dir}")
        out.catch_duty = _number_after(start[0]["detail"], "catch learned") if start else math.nan
        if scan_end:  # checked: the scan's estimate, then the duty that held
            out.scan_duty = _number_after(scan_end[0]["detail"], "balance duty")
            out.hold_duty = _number_after(end[-1]["detail"], "hold duty")
        else:
            out.hold_duty = out.scan_duty = _number_after(end[-1]["detail"], "balance duty")
        for c in out.checks:
            self.progress(f"{wire}: hold check at {c['detail']}")
        self.progress(f"{wire}: hold duty {out.hold_duty:.2f} counts (PRFC keeps {keep:g} x it; "
                      f"the scan read {out.scan_duty:.2f}, the catch alone learned "
                      f"{out.catch_duty:.2f}): {end[-1]['detail']}")

    # ----------------------------------------------------------------- all
    def run(self) -> CommissionResult:
        self.work.mkdir(parents=True, exist_ok=True)
        checks = self.checks()
        outcomes: list[WireOutcome] = []
        changes: list[str] = []
        for i, wire in enumerate(self.wires, 1):
            self.progress(f"== wire {wire} ({i} of {len(self.wires)})")
            problem = check_rig(checks, wire, self.rig)
            if problem:
                raise CommissionError(f"{wire}: check before heating failed: {problem}; "
                                      f"record: {checks.path}")
            o = WireOutcome(wire)
            d0, n0 = self._device_s, self._new_device_s
            self.ladder_of(wire, o)
            self.identify(wire, o)
            self.hold(wire, o)
            o.device_s, o.new_device_s = self._device_s - d0, self._new_device_s - n0
            o.section = self.section(o, checks)
            doc = read_fragment(self.out)
            new, diff = merge_wire_sections(doc, {wire: o.section})
            write_fragment(self.out, new, self.header(new))
            changes += diff
            self.progress(f"{wire}: written to {self.out}" + (
                "" if diff else " (unchanged)"))
            for line in diff:
                self.progress(f"  {line}")
            outcomes.append(o)
        return CommissionResult(self.out, outcomes, changes, self._device_s, self._new_device_s)

    def section(self, o: WireOutcome, checks: RunData) -> dict[str, Any]:
        assert o.phase is not None and o.chosen is not None and o.hold_run is not None
        ph = o.phase
        meta = checks.run_meta
        hello = meta.hello
        return {
            "heat_s": float(o.chosen.heat_s),
            "phase_resistances": phase_dict(ph.r_mf_ohm, ph.r_as_ohm, ph.r_af_ohm, ph.r_ms_ohm,
                                            ph.stroke_mm),
            "hold_duty": round(o.hold_duty, 2),
            "provenance": {
                "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
                "port": meta.port if meta.port is not None else str(self.port),
                "firmware": f"{hello.get('firmware', '?')} {hello.get('firmware_version', '')}".strip(),
                "smarig_version": __version__,
                "ambient_c": self.rig.recipe.rig.ambient_c,
                "runs": {"pulses": [f"{r.heat_s:g} s: {d}" for r, d in o.pulses],
                         "chosen": str(dict((r.heat_s, d) for r, d in o.pulses)[o.chosen.heat_s]),
                         "hold": str(o.hold_run)},
                "strokes_mm": {f"{r.heat_s:g}": round(r.stroke_mm, 4) for r, _ in o.pulses},
                "catch_duty": round(o.catch_duty, 2),
                "scan_duty": round(o.scan_duty, 2),
                "hold_checks": [c["detail"] for c in o.checks],
                "load_zero_n": round(load_zero_n(checks), 3),
                "device_s": round(o.device_s, 1),
            },
        }

    def header(self, doc: dict[str, Any]) -> str:
        ports = sorted({str(s.get("provenance", {}).get("port", "?"))
                        for s in (doc.get("commissioned") or {}).values() if isinstance(s, dict)})
        return (
            "Rig fragment produced by `smarig commission` (docs/operating.md, \"Commissioning\")\n"
            f"on {', '.join(ports)}: measured on that rig, not typed by hand. A recipe uses it\n"
            "with `include: <this file>`; each wire's section fills the recipe's per-wire keys\n"
            "(heating time, phase resistances, hold duty) that the recipe does not set itself.\n"
            "Re-run the command to update a wire; the other wires' sections are kept.\n"
            + ("These are SIMULATED wires' values (a rehearsal rig), not constants of any real\n"
               "wire: commission your own rig and include that fragment instead.\n"
               if ports and all(p.split(":", 1)[0] in ("sim", "avrsim") for p in ports) else ""))


def _number_after(detail: str, key: str) -> float:
    """The number after ``key`` in an event detail ("balance duty 12.34 counts (...)")."""
    try:
        return float(detail.split(key, 1)[1].split()[0])
    except (IndexError, ValueError):
        return math.nan
