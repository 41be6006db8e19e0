"""Recipe schemas of the closed-loop modes ``prfc``, ``prdfc`` and ``displacement``.

The phase resistances use the shape ``smarig identify --write`` produces, so
a recipe can ``include:`` that file::

    controller:
      phase_resistances:
        sma1: {r_mf_ohm: 1.515, r_as_ohm: 1.532, r_af_ohm: 1.473, r_ms_ohm: 1.471, stroke_mm: 0.88}
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from smarig.errors import RecipeError
from smarig.recipe.schema import Recipe, Segment, Strict, register_controller

Ohm = Annotated[float, Field(gt=0, le=100)]


class PhaseResCfg(Strict):
    """Corner resistances of one wire's major loop (ohm) and its stroke (mm)."""

    r_mf_ohm: Ohm
    r_as_ohm: Ohm
    r_af_ohm: Ohm
    r_ms_ohm: Ohm
    stroke_mm: Annotated[float, Field(gt=0, le=20)] | None = None

    @model_validator(mode="after")
    def _order(self) -> PhaseResCfg:
        if not self.r_as_ohm > self.r_af_ohm:
            raise ValueError(
                f"r_as_ohm ({self.r_as_ohm}) must exceed r_af_ohm ({self.r_af_ohm}): "
                "the resistance falls from R_as to R_af while the wire contracts"
            )
        return self


class GainsCfg(Strict):
    """PI(D) gains; units depend on the loop (see the field that holds them)."""

    kp: Annotated[float, Field(ge=0)]
    ki: Annotated[float, Field(ge=0)] = 0.0
    kd: Annotated[float, Field(ge=0)] = 0.0


class HoldCfg(Strict):
    """Resistance hold at R_ms (:class:`smarig.control.prfc.ResistanceHold`)."""

    kp: Annotated[float, Field(ge=0)] = Field(4000.0, description="PWM counts per ohm (thesis 4000)")
    ki: Annotated[float, Field(ge=0)] = Field(200.0, description="PWM counts per (ohm s)")
    kd: Annotated[float, Field(ge=0)] = Field(0.0, description="PWM counts s per ohm")
    max_duty: Annotated[float, Field(gt=0, le=255)] = Field(60.0, description="hard cap, counts")
    max_duty_per_wire: dict[str, Annotated[float, Field(gt=0, le=255)]] = Field(default_factory=dict)
    learn_s: Annotated[float, Field(gt=0, le=120)] = 10.0
    ceiling_factor: Annotated[float, Field(ge=0, le=10)] = 1.1
    ramp_ohm_s: Annotated[float, Field(ge=0)] = 1e-3
    keep: GainsCfg | None = Field(
        None, description="gains of the thermometer keep loop after the catch (counts/ohm)"
    )
    keep_margin_ohm: Annotated[float, Field(ge=0, le=0.05)] = 5e-4
    warm_start: bool = True
    update_s: Annotated[float, Field(ge=0, le=10)] = Field(
        0.0, description="the commanded hold duty changes at most this often, s (0: every frame)")


class HeatingCfg(Strict):
    volts: Annotated[float, Field(gt=0, le=5.0)] = 5.0
    max_heat_s: Annotated[float, Field(gt=0, le=600)] = Field(
        8.0, description="safety limit to reach R_af, s; the wire is cut past it"
    )
    max_heat_s_per_wire: dict[str, Annotated[float, Field(gt=0, le=600)]] = Field(
        default_factory=dict
    )
    min_heat_s: Annotated[float, Field(ge=0, le=60)] = 0.5


def _check_wires(names: list[str], given: dict, where: str, what: str) -> None:
    missing = [n for n in names if n not in given]
    if missing:
        raise RecipeError(
            f"{where}: controller.{what}: no entry for wire(s) {', '.join(missing)} "
            f"(rig.wires has {', '.join(names)}; include the file 'smarig identify --write' made)"
        )
    extra = [n for n in given if n not in names]
    if extra:
        raise RecipeError(
            f"{where}: controller.{what}: unknown wire(s) {', '.join(extra)} "
            f"(rig.wires has {', '.join(names)})"
        )


@register_controller("prfc")
class PRFCCfg(Strict):
    """Phase resistance feedback control (thesis chapter 4)."""

    cycles: Annotated[int, Field(ge=1, le=10000)] = 5
    order: list[str] | None = Field(None, description="heating order (default: rig order)")
    phase_resistances: dict[str, PhaseResCfg]
    hold: HoldCfg = HoldCfg()
    heating: HeatingCfg = HeatingCfg()
    hysteresis_ohm: Annotated[float, Field(ge=0, le=0.05)] = 0.002
    detect_tau_s: Annotated[float, Field(gt=0, le=10)] = 1.0
    settle_timeout_s: Annotated[float, Field(gt=0, le=600)] = 40.0
    martensite_fraction: Annotated[float, Field(gt=0, le=1.5)] = 0.9
    flat_s: Annotated[float, Field(gt=0, le=120)] = 5.0
    flat_mm: Annotated[float, Field(gt=0, le=1)] = 0.01
    min_cool_s: Annotated[float, Field(ge=0)] = 5.0
    max_cool_s: Annotated[float, Field(gt=0)] = 90.0
    start_s: Annotated[float, Field(ge=0)] = 2.0
    final_hold_s: Annotated[float, Field(ge=0)] = 2.0
    max_held: Annotated[int, Field(ge=1)] = 1
    dwell_s: Annotated[float, Field(ge=0)] = 0.0

    def check_against(self, recipe: Recipe, where: str) -> None:
        names = recipe.wire_names()
        if len(names) < 2:
            raise RecipeError(f"{where}: rig.wires: PRFC coordinates at least 2 wires, got {len(names)}")
        _check_wires(names, self.phase_resistances, where, "phase_resistances")
        if self.order is not None and sorted(self.order) != sorted(names):
            raise RecipeError(
                f"{where}: controller.order: expected each of {', '.join(names)} once, "
                f"got {', '.join(self.order)}"
            )
        if self.max_held >= len(names):
            raise RecipeError(
                f"{where}: controller.max_held: expected fewer than the {len(names)} wires, "
                f"got {self.max_held}"
            )
        _check_heat_limit(self.heating, recipe, where)

    def warnings(self) -> list[str]:
        out = []
        for name, p in self.phase_resistances.items():
            if p.r_ms_ohm >= p.r_af_ohm:
                out.append(
                    f"{name}: R_ms {p.r_ms_ohm:.4f} ohm is not below R_af {p.r_af_ohm:.4f} ohm: "
                    "the identifying cycle was probably overheated"
                )
        return out


def _check_heat_limit(h: HeatingCfg, recipe: Recipe, where: str) -> None:
    lim = recipe.interlocks.max_full_power_s
    full = 5.0 * recipe.interlocks.full_power_duty / 255
    if h.volts >= full:
        for name, s in [("(all)", h.max_heat_s), *h.max_heat_s_per_wire.items()]:
            if s >= lim:
                raise RecipeError(
                    f"{where}: controller.heating.max_heat_s {name}: {s:g} s reaches the "
                    f"interlock interlocks.max_full_power_s ({lim:g} s), which would end the run "
                    "before the controller's own cut"
                )


class RefCfg(Strict):
    """A displacement reference in mm (:mod:`smarig.control.references`)."""

    kind: Literal["step", "ramp", "square", "triangle", "staircase", "sine", "table", "segments"]
    start_s: Annotated[float, Field(ge=0)] = 5.0
    level_mm: float | None = None
    low_mm: float = 0.0
    duration_s: Annotated[float, Field(gt=0)] | None = None
    rise_s: Annotated[float, Field(ge=0)] | None = None
    period_s: Annotated[float, Field(gt=0)] | None = None
    cycles: Annotated[int, Field(ge=1)] = 1
    duty: Annotated[float, Field(gt=0, lt=1)] = 0.5
    steps: Annotated[int, Field(ge=1)] | None = None
    step_s: Annotated[float, Field(gt=0)] | None = None
    amplitude_mm: float | None = None
    offset_mm: float | None = None
    csv: str | None = Field(None, description="CSV file t_s,mm (relative to the recipe)")
    segments: list[Segment] | None = None
