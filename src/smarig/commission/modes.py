"""The two run modes of commissioning, registered like any run mode.

- ``pulse``: one full-voltage pulse of one wire (the binary controller), the run
  ending once that wire has cooled to its flat displacement tail
  (:class:`smarig.commission.controllers.CoolToFlatTail`);
- ``hold_scan``: heat one wire, catch it at R_ms and bracket its lowest holding
  duty, then check it in PRFC's first hold, raising it until it holds
  (:class:`smarig.commission.controllers.HoldScan`).

Both record like any run (run.yaml with this mode and its settings, events.csv),
so ``smarig analyze`` and ``smarig identify`` read them.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from smarig.commission.controllers import (
    CheckRules,
    CoolToFlatTail,
    HoldScan,
    ScanRules,
    TailRules,
)
from smarig.control import BinaryController, BinaryPlan, Controller
from smarig.control.pi import PIGains
from smarig.recipe import LoadedRecipe
from smarig.recipe.closed_loop import PhaseResCfg
from smarig.recipe.schema import Strict, register_controller
from smarig.runner.modes import register_mode
from smarig.types import PWM_MAX, SUPPLY_V

Pos = Annotated[float, Field(gt=0)]


class TailCfg(Strict):
    min_cool_s: Annotated[float, Field(ge=0)] = 5.0
    flat_s: Pos = 5.0
    flat_mm: Pos = 0.01
    recovered: Annotated[float, Field(gt=0, le=1)] = 0.05
    min_stroke_mm: Pos = 0.02
    max_cool_s: Pos = 150.0
    idle_s: Pos = 3.0
    idle_mm: Pos = 0.01

    def rules(self) -> TailRules:
        return TailRules(**self.model_dump())


@register_controller("pulse")
class PulseCfg(Strict):
    """One full-voltage pulse of one wire, then cooling to the flat tail."""

    wire: str
    heat_start_s: Annotated[float, Field(ge=0)] = 5.0
    heat_s: Annotated[float, Field(gt=0, le=600)]
    volts: Annotated[float, Field(gt=0, le=SUPPLY_V)] = SUPPLY_V
    tail: TailCfg = TailCfg()


class ScanCfg(Strict):
    start_s: Annotated[float, Field(ge=0)] = 5.0
    learn_s: Pos = 10.0
    step_s: Pos = 8.0
    fit_s: Pos = 4.0
    down: Annotated[float, Field(gt=0, lt=1)] = 0.88
    creep_um_s: Pos = 0.25
    creep_steps: Annotated[int, Field(ge=2, le=6)] = 2
    min_duty: Pos = 1.0
    max_duty: Annotated[float, Field(gt=0, le=PWM_MAX)] = 60.0
    hysteresis_ohm: Annotated[float, Field(ge=0)] = 0.002
    settle_timeout_s: Pos = 40.0
    detect_tau_s: Pos = 1.0
    floor_at_held: bool = False


class CheckCfg(Strict):
    """The hold check after the scan (:class:`smarig.commission.controllers.CheckRules`)."""

    hold_s: Pos = 60.0
    mean_s: Annotated[float, Field(gt=0, le=10)] = 1.0
    max_drift_mm: Pos = 0.015
    raise_fraction: Annotated[float, Field(gt=0, le=0.5)] = 0.05
    max_tries: Annotated[int, Field(ge=0, le=10)] = 6
    keep_factor: Annotated[float, Field(ge=1.0, le=2.0)] = 1.02
    recool: bool = False
    top_mean_s: Annotated[float, Field(gt=0, le=5)] = 0.5
    top_fraction: Annotated[float, Field(ge=0, lt=0.5)] = 0.01
    top_mm: Annotated[float, Field(ge=0)] = 0.005
    reheat_fraction: Annotated[float, Field(gt=0, le=1)] = 0.5
    early_s: Pos = 10.0
    early_factor: Annotated[float, Field(ge=0)] = 3.0
    skip_rungs: Annotated[int, Field(ge=0, le=5)] = 2
    warm_full_hold: bool = True


@register_controller("hold_scan")
class HoldScanCfg(Strict):
    """Heat one wire to R_af (at most ``heat_s``), catch it at R_ms, scan its hold duty."""

    wire: str
    heat_s: Annotated[float, Field(gt=0, le=600)]
    volts: Annotated[float, Field(gt=0, le=SUPPLY_V)] = SUPPLY_V
    phase_resistances: PhaseResCfg
    kp: Annotated[float, Field(ge=0)] = 4000.0
    ki: Annotated[float, Field(ge=0)] = 200.0
    ramp_ohm_s: Annotated[float, Field(ge=0)] = 1e-3
    scan: ScanCfg = ScanCfg()
    check: CheckCfg = CheckCfg()
    tail: TailCfg = TailCfg()
    #: a ladder pulse of pulse_s that runs on into the scan only if its stroke lies
    #: within continue_stroke_mm (else the run ends as a plain pulse at its flat tail)
    pulse_s: Annotated[float, Field(gt=0, le=600)] | None = None
    continue_stroke_mm: tuple[float, float] | None = None
    continue_if_short_mm: tuple[float, float] | None = None
    #: after the hold's release, cool to the flat tail (False: end at the release, heaters
    #: off: the commissioning's last run, which nothing follows)
    cool_after: bool = True


def _index(loaded: LoadedRecipe, wire: str) -> int:
    from smarig.errors import RecipeError

    names = loaded.recipe.wire_names()
    if wire not in names:
        raise RecipeError(f"controller.wire: no wire named {wire!r} (rig.wires has "
                          f"{', '.join(names)})")
    return names.index(wire)


def build_pulse(c: PulseCfg, loaded: LoadedRecipe) -> Controller:
    k = _index(loaded, c.wire)
    plans: list[BinaryPlan | None] = [None] * len(loaded.recipe.wire_names())
    plans[k] = BinaryPlan(heat_start_s=c.heat_start_s, heat_s=c.heat_s, volts=c.volts)

    def replan(start_s: float) -> BinaryController:
        moved = list(plans)
        moved[k] = BinaryPlan(heat_start_s=start_s, heat_s=c.heat_s, volts=c.volts)
        return BinaryController(tuple(moved))

    # the heating waits for the rig to be at rest (TailRules idle_s, idle_mm)
    return CoolToFlatTail(BinaryController(tuple(plans)), k, c.heat_start_s + c.heat_s,
                          c.tail.rules(), replan=replan, heat_start_s=c.heat_start_s)


def build_hold_scan(c: HoldScanCfg, loaded: LoadedRecipe) -> Controller:
    k = _index(loaded, c.wire)
    p = c.phase_resistances
    return HoldScan(len(loaded.recipe.wire_names()), k, r_as=p.r_as_ohm, r_af=p.r_af_ohm,
                    r_ms=p.r_ms_ohm, heat_s=c.heat_s, volts=c.volts,
                    gains=PIGains(c.kp, c.ki), ramp_ohm_s=c.ramp_ohm_s,
                    rules=ScanRules(**c.scan.model_dump()), tail=c.tail.rules(),
                    check=CheckRules(**c.check.model_dump()), pulse_s=c.pulse_s,
                    continue_stroke_mm=c.continue_stroke_mm,
                    continue_if_short_mm=c.continue_if_short_mm,
                    cutoff_hz=loaded.recipe.filter.cutoff_hz, cool_after=c.cool_after)


register_mode("pulse", PulseCfg, build_pulse)
register_mode("hold_scan", HoldScanCfg, build_hold_scan)
