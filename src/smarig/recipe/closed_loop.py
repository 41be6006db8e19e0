"""Recipe schemas of the closed-loop modes ``prfc``, ``prdfc`` and ``displacement``.

The phase resistances use the shape ``smarig identify --write`` produces, so
a recipe can ``include:`` that file::

    controller:
      phase_resistances:
        sma1: {r_mf_ohm: 1.515, r_as_ohm: 1.532, r_af_ohm: 1.473, r_ms_ohm: 1.471, stroke_mm: 0.88}
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from smarig.errors import RecipeError
from smarig.recipe.schema import Recipe, Segment, Strict, register_controller
from smarig.types import PWM_MAX, SUPPLY_V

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


class HoldCfg(Strict):
    """Resistance hold at R_ms (:class:`smarig.control.hold.ResistanceHold`): the keys
    PRFC and PRDFC share."""

    kp: Annotated[float, Field(ge=0)] = Field(4000.0, description="PWM counts per ohm (thesis 4000)")
    ki: Annotated[float, Field(ge=0)] = Field(200.0, description="PWM counts per (ohm s)")
    kd: Annotated[float, Field(ge=0)] = Field(0.0, description="PWM counts s per ohm")
    max_duty: Annotated[float, Field(gt=0, le=PWM_MAX)] = Field(60.0, description="hard cap, counts")
    max_duty_per_wire: dict[str, Annotated[float, Field(gt=0, le=PWM_MAX)]] = Field(default_factory=dict)
    learn_s: Annotated[float, Field(gt=0, le=120)] = 10.0
    ceiling_factor: Annotated[float, Field(ge=0, le=10)] = 1.1
    ramp_ohm_s: Annotated[float, Field(ge=0)] = 1e-3

    @model_validator(mode="before")
    @classmethod
    def _prfc_only(cls, data: Any) -> Any:
        # PRDFC's hold has no warm start or update period of its own: refuse them by name
        # rather than as unknown keys, and say what PRDFC has instead
        if cls is HoldCfg and isinstance(data, dict):
            for key, instead in (
                ("warm_start", "its later holds start warm with controller.hold_warm_start"),
                ("update_s", "its hold duty changes every frame"),
            ):
                if key in data:
                    raise ValueError(f"controller.hold.{key} is a PRFC key that PRDFC does not "
                                     f"use ({instead})")
        return data


class PRFCHoldCfg(HoldCfg):
    """PRFC's resistance hold: the keys of :class:`HoldCfg`, its warm start and update
    period, and the balance hold's (:class:`smarig.control.hold.BalanceHold`)."""

    warm_start: bool = True
    update_s: Annotated[float, Field(ge=0, le=10)] = Field(
        0.0, description="the commanded hold duty changes at most this often, s (0: every frame)")

    mode: Literal["catch", "balance"] = Field(
        "catch", description="balance: PI catch, then the learned balance duty; "
        "catch: the PI with a learned ceiling throughout")
    keep_factor: Annotated[float, Field(gt=0, le=3)] = Field(
        1.05, description="balance hold: keep duty over the learned balance duty")
    balance_fraction: Annotated[float, Field(gt=0, le=1)] = Field(
        0.5, description="balance hold: last fraction of the catch averaged for the balance")
    balance_weight: Annotated[float, Field(gt=0, le=1)] = Field(
        1.0, description="balance hold: weight of a new catch in the learned balance")
    first_duty_per_wire: dict[str, Annotated[float, Field(ge=0, le=PWM_MAX)]] = Field(
        default_factory=dict,
        description="balance hold: balance duty (counts) before a wire's first hold")
    dither: bool = Field(False, description="hold duties dithered to their fractional mean")
    early_ohm: Annotated[float, Field(ge=0, le=0.05)] = Field(
        0.0, description="balance hold: start at R_ms + this while R still falls, for a wire "
        "whose front starts at its R_ms, ohm (0: off)")


class HeatingCfg(Strict):
    volts: Annotated[float, Field(gt=0, le=SUPPLY_V)] = SUPPLY_V
    max_heat_s: Annotated[float, Field(gt=0, le=600)] = Field(
        8.0, description="safety limit to reach R_af, s; the wire is cut past it"
    )
    max_heat_s_per_wire: dict[str, Annotated[float, Field(gt=0, le=600)]] = Field(
        default_factory=dict
    )
    heat_s: Annotated[float, Field(gt=0, le=600)] | None = Field(
        None, description="PRFC: heating time, s: heating also ends after this long once the "
        "wire contracts (R fell 40 % of R_as - R_af), as a binary pulse of that length; "
        "a wire not contracting by then is cut (None: heating ends at R_af only)")
    heat_s_per_wire: dict[str, Annotated[float, Field(gt=0, le=600)]] = Field(
        default_factory=dict, description="PRFC: heating time per wire, s (overrides heat_s)")
    min_heat_s: Annotated[float, Field(ge=0, le=60)] = 0.5
    smoothed_end: bool = Field(
        False, description="PRFC: R_af tested on R smoothed once more, not on one frame")
    smoothed_end_tau_s: Annotated[float, Field(gt=0, le=5)] = Field(
        0.25, description="PRFC: time constant of that smoothing, s")

    def max_heat_s_of(self, wire: str) -> float:
        """Wire's safety limit, s (its per-wire entry, else ``max_heat_s``)."""
        return self.max_heat_s_per_wire.get(wire, self.max_heat_s)

    def heat_s_of(self, wire: str) -> float:
        """Wire's heating time, s (its per-wire entry, else ``heat_s``; inf: none)."""
        v = self.heat_s_per_wire.get(wire, self.heat_s)
        return math.inf if v is None else float(v)


def _check_known_wires(names: list[str], given: dict, where: str, what: str) -> None:
    """A per-wire mapping at ``controller.<what>`` names only rig wires (a misspelt name
    would otherwise be ignored without a word)."""
    extra = [n for n in given if n not in names]
    if extra:
        raise RecipeError(
            f"{where}: controller.{what}: unknown wire(s) {', '.join(extra)} "
            f"(rig.wires has {', '.join(names)})"
        )


def _check_wires(names: list[str], given: dict, where: str, what: str) -> None:
    missing = [n for n in names if n not in given]
    if missing:
        raise RecipeError(
            f"{where}: controller.{what}: no entry for wire(s) {', '.join(missing)} "
            f"(rig.wires has {', '.join(names)}; include the file 'smarig identify --write' made)"
        )
    _check_known_wires(names, given, where, what)


@register_controller("prfc")
class PRFCCfg(Strict):
    """Phase resistance feedback control (thesis chapter 4)."""

    cycles: Annotated[int, Field(ge=1, le=10000)] = 5
    order: list[str] | None = Field(None, description="heating order (default: rig order)")
    phase_resistances: dict[str, PhaseResCfg]
    hold: PRFCHoldCfg = PRFCHoldCfg()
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
        h = self.heating
        for what, per in (("heating.max_heat_s_per_wire", h.max_heat_s_per_wire),
                          ("heating.heat_s_per_wire", h.heat_s_per_wire),
                          ("hold.max_duty_per_wire", self.hold.max_duty_per_wire),
                          ("hold.first_duty_per_wire", self.hold.first_duty_per_wire)):
            _check_known_wires(names, per, where, what)
        for n in names:
            hs, lim = h.heat_s_of(n), h.max_heat_s_of(n)
            if math.isfinite(hs) and hs >= lim:
                raise RecipeError(
                    f"{where}: controller.heating.heat_s {n}: {hs:g} s is not below its safety "
                    f"limit max_heat_s ({lim:g} s)"
                )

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
    full = SUPPLY_V * recipe.interlocks.full_power_duty / PWM_MAX
    if h.volts >= full:
        for name, s in [("(all)", h.max_heat_s), *h.max_heat_s_per_wire.items()]:
            if s >= lim:
                raise RecipeError(
                    f"{where}: controller.heating.max_heat_s {name}: {s:g} s reaches the "
                    f"interlock interlocks.max_full_power_s ({lim:g} s), which would end the run "
                    "before the controller's own cut"
                )


_NEEDS = {
    "step": ("level_mm", "duration_s"),
    "ramp": ("level_mm", "rise_s", "duration_s"),
    "square": ("level_mm", "period_s"),
    "triangle": ("level_mm", "period_s"),
    "staircase": ("level_mm", "steps", "step_s"),
    "sine": ("offset_mm", "amplitude_mm", "period_s"),
    "table": ("csv",),
    "segments": ("segments",),
}


class RefCfg(Strict):
    """A displacement reference in mm (:mod:`smarig.control.references`).

    ``step``: level_mm for duration_s; ``ramp``: up to level_mm in rise_s, held
    duration_s; ``square``: cycles periods of period_s between level_mm and
    low_mm (duty: fraction high; first: the level each period starts at);
    ``triangle``: cycles rises to level_mm over period_s; ``staircase``: steps
    steps of step_s up to level_mm and back, or levels_mm in order, each held
    step_s (reversals inside the loop); ``sine``: offset_mm + amplitude_mm
    sin(2 pi t / period_s + phase_deg); ``table``: a CSV file of ``t_s,mm`` (relative to
    the recipe file); ``segments``: waveform segments in mm. All start at
    start_s and end back at 0 mm.
    """

    kind: Literal["step", "ramp", "square", "triangle", "staircase", "sine", "table", "segments"]
    start_s: Annotated[float, Field(ge=0)] = 5.0
    level_mm: Annotated[float, Field(ge=0, le=10)] | None = None
    low_mm: Annotated[float, Field(ge=0, le=10)] = 0.0
    duration_s: Annotated[float, Field(gt=0)] | None = None
    rise_s: Annotated[float, Field(gt=0)] | None = None
    period_s: Annotated[float, Field(gt=0)] | None = None
    cycles: Annotated[int, Field(ge=1)] = 1
    duty: Annotated[float, Field(gt=0, lt=1)] = 0.5
    first: Literal["high", "low"] = Field(
        "high", description="square: level each period starts at (low: the final fall is from high)")
    steps: Annotated[int, Field(ge=1)] | None = None
    step_s: Annotated[float, Field(gt=0)] | None = None
    amplitude_mm: float | None = None
    offset_mm: float | None = None
    phase_deg: Annotated[float, Field(ge=-360, le=360)] = Field(
        0.0, description="sine: phase at start_s, degrees (-90: start at the trough)")
    lead_s: Annotated[float, Field(ge=0, le=600)] = Field(
        0.0, description="sine: ramp from 0 to the sine's first value over this time first, s")
    levels_mm: list[Annotated[float, Field(ge=0, le=10)]] | None = Field(
        None, description="staircase: the levels in order, each held step_s (instead of "
        "level_mm and steps; a level below the previous one is a reversal)")
    csv: str | None = Field(None, description="CSV file t_s,mm (relative to the recipe)")
    segments: list[Segment] | None = None

    @model_validator(mode="after")
    def _needs(self) -> RefCfg:
        needs = _NEEDS[self.kind]
        if self.kind == "staircase" and self.levels_mm:
            needs = ("step_s",)
        missing = [f for f in needs if getattr(self, f) is None]
        if missing:
            raise ValueError(f"a {self.kind} reference needs {', '.join(missing)}")
        return self

    def peak_mm(self) -> float | None:
        """Largest reference value, when it follows from the fields (not for tables)."""
        if self.kind in ("table", "segments"):
            return None
        if self.kind == "sine":
            return (self.offset_mm or 0.0) + abs(self.amplitude_mm or 0.0)
        if self.kind == "staircase" and self.levels_mm:
            return max(self.levels_mm)
        return max(self.level_mm or 0.0, self.low_mm)


class DispGainsCfg(Strict):
    kp: Annotated[float, Field(ge=0)] = Field(1000.0, description="PWM counts per mm (thesis 1000)")
    ki: Annotated[float, Field(ge=0)] = Field(300.0, description="PWM counts per (mm s)")
    kd: Annotated[float, Field(ge=0)] = Field(0.0, description="PWM counts s per mm")


@register_controller("displacement")
class DisplacementCfg(Strict):
    """Traditional displacement PI, the same duty on every wire (thesis eq. 5-1)."""

    reference: RefCfg
    gains: DispGainsCfg = DispGainsCfg()
    wires: list[str] | None = Field(None, description="wires driven (default: all)")
    cool_s: Annotated[float, Field(ge=0, le=3600)] = 60.0
    phase_resistances: dict[str, PhaseResCfg] = Field(
        default_factory=dict, description="optional: only used to warn about the stroke asked"
    )

    def check_against(self, recipe: Recipe, where: str) -> None:
        _check_duration(self.reference, self.cool_s, recipe, where)

    def warnings(self) -> list[str]:
        peak = self.reference.peak_mm()
        total = sum(p.stroke_mm or 0.0 for p in self.phase_resistances.values())
        if peak is not None and total and peak > total:
            return [f"reference peaks at {peak:.3f} mm, the wires' identified strokes add up to "
                    f"{total:.3f} mm"]
        return []


def reference_of(ref: RefCfg, points: tuple[list[float], list[float]] | None = None):
    """The :class:`smarig.control.references.Reference` of a recipe section (tables: ``points``)."""
    from smarig.control.references import from_fields

    d = ref.model_dump(exclude={"kind", "csv", "segments"})
    segs = [sg.model_dump() for sg in ref.segments] if ref.segments else None
    return from_fields(ref.kind, segs=segs, points=points, **d)


def _check_duration(ref: RefCfg, cool_s: float, recipe: Recipe, where: str) -> None:
    if ref.kind in ("table", "segments"):
        return
    end = reference_of(ref).end_s + cool_s
    if recipe.duration_s < end:
        raise RecipeError(
            f"{where}: duration_s: {recipe.duration_s:g} s ends before the reference and its "
            f"cooling ({end:g} s = reference end + cool_s)"
        )


@register_controller("prdfc")
class PRDFCCfg(Strict):
    """Phase resistance with displacement feedback control (thesis chapter 5)."""

    reference: RefCfg
    gains: DispGainsCfg = DispGainsCfg()
    order: list[str] | None = Field(None, description="wire of each part, first to last")
    phase_resistances: dict[str, PhaseResCfg]
    margin_mm: Annotated[float, Field(ge=0, le=5)] = Field(
        0.05, description="each part is the wire's identified stroke minus this"
    )
    parts_mm: dict[str, Annotated[float, Field(gt=0, le=20)]] = Field(
        default_factory=dict, description="explicit part sizes by wire (default: stroke - margin)"
    )
    hold: HoldCfg = HoldCfg()
    handover_tol_mm: Annotated[float, Field(ge=0, le=1)] = 0.01
    handover_s: Annotated[float, Field(ge=0, le=60)] = 2.0
    approach: Literal["reference", "part_end"] = Field(
        "reference", description="target of a wire whose part the reference exceeds: the "
        "reference (hands over with any Kp, also Ki = 0) or the end of its part")
    hold_start_duty: dict[str, Annotated[float, Field(ge=0, le=PWM_MAX)]] = Field(
        default_factory=dict, description="duty a wire's first hold starts from, counts "
        "(default: 0, the duty at the catch)")
    hold_warm_start: bool = Field(False, description="later holds start from the previous "
                                  "hold's mean duty (off: from hold_start_duty)")
    hold_cap_factor: Annotated[float, Field(ge=1, le=3)] | None = Field(
        None, description="cap a wire's hold duty at this times its hold_start_duty (the "
        "commissioned balance duty; also under hold.max_duty); None: no such cap")
    stall_s: Annotated[float, Field(ge=0, le=120)] = Field(
        0.0, description="a tracking wire that gains under stall_mm over this long while the "
        "reference asks for more has stalled: it hands over there (the last wire: its loop "
        "is capped), s; 0: off")
    stall_mm: Annotated[float, Field(gt=0, le=0.5)] = 0.005
    stall_last_s: Annotated[float, Field(gt=0, le=120)] = Field(
        3.0, description="the last wire's stall window, s (its loop is then capped)")
    hysteresis_ohm: Annotated[float, Field(ge=0, le=0.05)] = 0.002
    detect_tau_s: Annotated[float, Field(gt=0, le=10)] = 1.0
    settle_timeout_s: Annotated[float, Field(gt=0, le=600)] = 40.0
    cool_s: Annotated[float, Field(ge=0, le=3600)] = 60.0

    def hold_caps(self, names: list[str]) -> tuple[float, ...]:
        """Each wire's hold duty cap, counts: ``hold.max_duty`` (or its per-wire entry),
        and with ``hold_cap_factor`` at most that times the wire's ``hold_start_duty``."""
        out = []
        for n in names:
            cap = self.hold.max_duty_per_wire.get(n, self.hold.max_duty)
            start = self.hold_start_duty.get(n)
            if self.hold_cap_factor is not None and start is not None and start > 0:
                cap = min(cap, self.hold_cap_factor * start)
            out.append(float(cap))
        return tuple(out)

    def part_sizes(self, names: list[str]) -> dict[str, float]:
        out = {}
        for n in names:
            if n in self.parts_mm:
                out[n] = self.parts_mm[n]
            else:
                stroke = self.phase_resistances[n].stroke_mm
                out[n] = max(0.0, (stroke or 0.0) - self.margin_mm)
        return out

    def check_against(self, recipe: Recipe, where: str) -> None:
        names = recipe.wire_names()
        if len(names) < 2:
            raise RecipeError(f"{where}: rig.wires: PRDFC splits the reference over at least 2 "
                              f"wires, got {len(names)}")
        _check_wires(names, self.phase_resistances, where, "phase_resistances")
        _check_known_wires(names, self.hold_start_duty, where, "hold_start_duty")
        _check_known_wires(names, self.hold.max_duty_per_wire, where, "hold.max_duty_per_wire")
        if self.order is not None and sorted(self.order) != sorted(names):
            raise RecipeError(f"{where}: controller.order: expected each of {', '.join(names)} "
                              f"once, got {', '.join(self.order)}")
        for n, p in self.phase_resistances.items():
            if n not in self.parts_mm and p.stroke_mm is None:
                raise RecipeError(f"{where}: controller.phase_resistances.{n}.stroke_mm: needed "
                                  "for the part split (or give controller.parts_mm)")
        sizes = self.part_sizes(names)
        bad = [n for n, v in sizes.items() if v <= 0]
        if bad:
            raise RecipeError(f"{where}: controller.margin_mm: {self.margin_mm:g} mm leaves no "
                              f"part for {', '.join(bad)}")
        _check_duration(self.reference, self.cool_s, recipe, where)

    def warnings(self) -> list[str]:
        out = []
        names = self.order or list(self.phase_resistances)
        sizes = self.part_sizes(names)
        for n in names:
            stroke = self.phase_resistances[n].stroke_mm
            if stroke is not None and sizes[n] > stroke:
                out.append(f"{n}: part {sizes[n]:.3f} mm exceeds its identified stroke "
                           f"{stroke:.3f} mm: the wire overheats and the total overshoots")
        peak = self.reference.peak_mm()
        total = sum(sizes.values())
        if peak is not None and peak > total:
            last = names[-1]
            stroke = self.phase_resistances[last].stroke_mm or 0.0
            need = peak - (total - sizes[last])
            out.append(f"reference peaks at {peak:.3f} mm, the parts add up to {total:.3f} mm: "
                       f"{last} (last) is asked for {need:.3f} mm, its identified stroke is "
                       f"{stroke:.3f} mm")
        return out


class TrackObserverCfg(Strict):
    """Observer gains of the tracking mode (docs/tracking.md)."""

    disp_gain: Annotated[float, Field(ge=0, le=1)] = Field(
        0.3, description="fraction of the displacement innovation removed per sample")
    resistance_gain: Annotated[float, Field(ge=0, le=1)] = Field(
        0.01, description="fraction of the resistance-implied temperature error removed per sample")
    max_step_k: Annotated[float, Field(gt=0, le=20)] = Field(
        2.0, description="largest temperature correction per sample, K")
    ambient_tau_s: Annotated[float, Field(ge=0, le=3600)] = Field(
        0.0, description="time constant of the ambient (heat-loss) bias estimate, s "
        "(0, the default: the recipe's ambient is taken as exact; 30 is the value measured "
        "in docs/tracking.md, off by default because it can run away in a large transient)")
    ambient_max_k: Annotated[float, Field(ge=0, le=30)] = Field(
        10.0, description="largest ambient bias estimated, K either way from rig.ambient_c")


class TrackGainsCfg(DispGainsCfg):
    """The displacement PI's gains, with the tracker's lower defaults (feedforward does the rest)."""

    kp: Annotated[float, Field(ge=0)] = Field(200.0, description="PWM counts per mm")
    ki: Annotated[float, Field(ge=0)] = Field(40.0, description="PWM counts per (mm s)")


@register_controller("tracking")
class TrackingCfg(Strict):
    """Model-based tracking: inverse-model feedforward, observer and PI on one wire."""

    reference: RefCfg
    wire: str | None = Field(None, description="the wire driven (default: the first); the "
                             "others stay off")
    model: str | None = Field(
        None, description="wire model: a preset name or file:PATH (a smarig fit file; "
        "default: the wire's rig preset)")
    horizon_s: Annotated[float, Field(gt=0, le=30)] = Field(
        1.0, description="feedforward horizon, s")
    preview: Literal["ramps", "future", "slope"] = Field(
        "ramps", description="feedforward target: ref(t) plus its change along its ramps "
        "over the horizon, steps left out (ramps); ref(t + horizon_s) (future); ref(t) + "
        "horizon_s * slope(t) (slope)")
    lookahead_s: Annotated[float, Field(ge=0, le=60)] = Field(
        10.0, description="switching preview: how far ahead the reference is read for its "
        "falls and rises, s (0: off)")
    switch_tol_mm: Annotated[float, Field(gt=0, le=1)] = Field(
        0.02, description="switching preview: a future reference value counts as a fall or "
        "rise when it differs from the present one by more than this, mm")
    gains: TrackGainsCfg = TrackGainsCfg()
    observer: TrackObserverCfg = TrackObserverCfg()
    settle_s: Annotated[float, Field(ge=0, le=3600)] = Field(
        90.0, description="model idles this long at the pulse duty before the run, s")
    pulse_us: Annotated[float, Field(ge=0, le=10000)] = Field(
        1100.0, description="measurement pulse on-time, us (ignored with rig.pulse false)")
    feasibility_tol_mm: Annotated[float, Field(gt=0, le=1)] = Field(
        0.02, description="the feasibility check warns where the model cannot follow the "
        "reference within this, mm")
    cool_s: Annotated[float, Field(ge=0, le=3600)] = 60.0

    def check_against(self, recipe: Recipe, where: str) -> None:
        names = recipe.wire_names()
        if self.wire is not None and self.wire not in names:
            raise RecipeError(f"{where}: controller.wire: no wire named {self.wire!r} "
                              f"(rig.wires has {', '.join(names)})")
        _check_duration(self.reference, self.cool_s, recipe, where)
