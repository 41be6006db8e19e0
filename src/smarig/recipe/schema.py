"""Recipe schema: the YAML an engineer edits, as validated pydantic models.

Every section forbids unknown keys, so a typo is an error that names the key
instead of a silently ignored setting. Controller sections are registered per
run mode (:func:`register_controller`), so a new mode adds its own schema.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from smarig.types import PWM_MAX, SUPPLY_V


class Strict(BaseModel):
    # inf and nan are refused everywhere: every float of a recipe is a finite
    # quantity or limit (an `.inf` limit would silently turn a check off)
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


#: Longest accepted device watchdog, ms (docs/operating.md, "Safety"): after a host
#: crash the heater stays at its last duty this long; 1 s at full power warms a
#: 0.5 mm wire by about 20 K.
MAX_WATCHDOG_MS = 1000


class HeatBudgetCfg(Strict):
    """The wire's heat budget (docs/operating.md, "Safety"): an estimated-temperature
    limit the runner enforces in every mode."""

    max_temp_c: Annotated[float, Field(gt=0, le=200)] = Field(
        default=120.0, description="limit on the estimated wire temperature, °C"
    )
    ambient_c: Annotated[float, Field(ge=-30, le=80)] | None = Field(
        None, description="air temperature around the wire, °C (default: rig.ambient_c, "
        "else the preset's)"
    )
    supply_v: Annotated[float, Field(gt=0, le=48)] = Field(
        default=SUPPLY_V, description="heating supply, V"
    )
    disable: bool = Field(
        False, description="turn this wire's heat budget off (logged in events.csv and "
        "summary.json, warned at start)"
    )


class WireCfg(Strict):
    """One wire of the rig, in the order of the device's channels."""

    name: Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$")]
    preset: str | None = Field(
        None, description="plant preset simulated for this wire on sim:// (e.g. sma1)"
    )
    r_shunt_ohm: Annotated[float, Field(gt=0, le=100)] = 1.1
    heat_budget: HeatBudgetCfg | None = Field(
        None, description="this wire's heat budget (default: rig.heat_budget)"
    )


class RigCfg(Strict):
    wires: Annotated[list[WireCfg], Field(min_length=1, max_length=8)]
    sample_rate_hz: Annotated[int, Field(ge=10, le=100)] = 20
    pulse: bool = Field(True, description="measurement pulse (MOSFET fully on while reading)")
    watchdog_ms: Annotated[int, Field(ge=50, le=MAX_WATCHDOG_MS)] = 300
    heat_budget: HeatBudgetCfg = Field(
        default_factory=HeatBudgetCfg,
        description="heat budget of every wire without its own (docs/operating.md, \"Safety\")",
    )
    allow_no_watchdog: bool = Field(
        False, description="run on a board without a watchdog (the thesis's legacy sketch): "
        "a host crash then leaves the heater on"
    )
    protocol: Literal["smarig", "legacy", "auto"] = "auto"
    channels: list[Annotated[int, Field(ge=0, le=7)]] | None = Field(
        None,
        description="device channel of each wire, in the order of rig.wires (the thesis's "
        "sketch: 0..2 on PWM pins 3, 4, 5); default wire k on channel k",
    )
    ambient_c: float | None = Field(
        None, description="ambient temperature passed to a simulated rig (sim://) when its URL has none"
    )

    @model_validator(mode="after")
    def _unique_names(self) -> RigCfg:
        names = [w.name for w in self.wires]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"wire names must be unique, repeated: {sorted(dup)}")
        ch = self.channels
        if ch is not None:
            if len(ch) != len(names):
                raise ValueError(
                    f"channels: {len(ch)} given for {len(names)} wire(s) ({', '.join(names)}); "
                    "expected one device channel per wire"
                )
            if len(set(ch)) != len(ch):
                raise ValueError(f"channels: each wire needs its own channel, got {ch}")
        return self


class CalibrationCfg(Strict):
    vref_v: Annotated[float, Field(gt=0, le=10)] = 5.0
    adc_max: Annotated[int, Field(gt=0)] = 1023
    disp_mm_per_v: float = 1.0
    load_n_per_v: float = 2.0
    load_zero_v: float = 0.25


class FilterCfg(Strict):
    order: Annotated[int, Field(ge=1, le=8)] = 3
    cutoff_hz: Annotated[float, Field(gt=0)] = 2.0


class InterlockCfg(Strict):
    max_full_power_s: Annotated[float, Field(gt=0, le=600)] = Field(
        default=15.0, description="longest continuous heating at >= full_power_duty per wire, s"
    )
    full_power_duty: Annotated[int, Field(ge=1, le=PWM_MAX)] = 230
    silence_timeout_s: Annotated[float, Field(gt=0, le=60)] = Field(
        default=2.0, description="wall-clock seconds without a valid frame before the run fails"
    )
    r_min_ohm: Annotated[float, Field(ge=0)] = 0.5
    r_max_ohm: Annotated[float, Field(gt=0)] = 5.0
    r_out_of_range_s: Annotated[float, Field(gt=0)] = Field(
        default=1.0,
        description="how long a measurable resistance may stay out of range (or a measured "
        "wire show no resistance at all), s",
    )
    max_bad_line_fraction: Annotated[float, Field(ge=0, le=1)] = Field(
        default=0.1, description="largest share of bad device lines over bad_line_window lines"
    )
    bad_line_window: Annotated[int, Field(ge=10, le=100000)] = Field(
        default=50, description="lines over which max_bad_line_fraction is judged"
    )

    @model_validator(mode="after")
    def _range(self) -> InterlockCfg:
        if self.r_min_ohm >= self.r_max_ohm:
            raise ValueError(
                f"r_min_ohm ({self.r_min_ohm}) must be below r_max_ohm ({self.r_max_ohm})"
            )
        return self


_CONTROLLERS: dict[str, type[Strict]] = {}


def register_controller(mode: str):
    """Class decorator: ``@register_controller("prfc")`` on a controller schema."""

    def deco(cls: type[Strict]) -> type[Strict]:
        _CONTROLLERS[mode] = cls
        return cls

    return deco


def controller_schema(mode: str) -> type[Strict]:
    try:
        return _CONTROLLERS[mode]
    except KeyError:
        raise KeyError(
            f"unknown mode {mode!r} (known: {', '.join(sorted(_CONTROLLERS))})"
        ) from None


def known_modes() -> list[str]:
    return sorted(_CONTROLLERS)


@register_controller("binary")
class BinaryCfg(Strict):
    """Binary heating (chapter 3)."""

    heat_start_s: Annotated[float, Field(ge=0)] = 5.0
    heat_s: Annotated[float, Field(gt=0, le=600)] = 5.0
    volts: Annotated[float, Field(ge=0, le=SUPPLY_V)] = SUPPLY_V
    period_s: Annotated[float, Field(gt=0)] | None = None
    cycles: Annotated[int, Field(ge=1, le=10000)] = 1
    wires: list[str] | None = Field(None, description="wires to heat (default: all)")
    heat_s_per_wire: dict[str, Annotated[float, Field(gt=0, le=600)]] = Field(
        default_factory=dict, description="heating time overrides by wire name"
    )

    @model_validator(mode="after")
    def _period(self) -> BinaryCfg:
        longest = max([self.heat_s, *self.heat_s_per_wire.values()])
        if self.cycles > 1 and self.period_s is None:
            raise ValueError("cycles > 1 needs period_s")
        if self.period_s is not None and self.period_s <= longest:
            raise ValueError(
                f"period_s ({self.period_s}) must exceed the heating time ({longest})"
            )
        return self


class _Seg(Strict):
    pass


class HoldSeg(_Seg):
    kind: Literal["hold"]
    value: float
    duration_s: Annotated[float, Field(ge=0)]


class RampSeg(_Seg):
    kind: Literal["ramp"]
    to: float
    duration_s: Annotated[float, Field(ge=0)] | None = None
    slope_per_s: Annotated[float, Field(gt=0)] | None = None

    @model_validator(mode="after")
    def _one(self) -> RampSeg:
        if (self.duration_s is None) == (self.slope_per_s is None):
            raise ValueError("a ramp takes exactly one of duration_s or slope_per_s")
        return self


class TrianglesSeg(_Seg):
    kind: Literal["triangles"]
    peaks: Annotated[list[float], Field(min_length=1)]
    trough: float = 0.0
    slope_per_s: Annotated[float, Field(gt=0)]


class SquareSeg(_Seg):
    kind: Literal["square"]
    high: float
    low: float = 0.0
    period_s: Annotated[float, Field(gt=0)]
    cycles: Annotated[int, Field(ge=1)] = 1
    duty: Annotated[float, Field(gt=0, lt=1)] = 0.5


class SineSeg(_Seg):
    kind: Literal["sine"]
    offset: float
    amplitude: float
    period_s: Annotated[float, Field(gt=0)]
    cycles: Annotated[int, Field(ge=1)] = 1
    points_per_period: Annotated[int, Field(ge=4, le=1000)] = 40


class TableSeg(_Seg):
    kind: Literal["table"]
    times_s: Annotated[list[float], Field(min_length=2)]
    values: Annotated[list[float], Field(min_length=2)]

    @model_validator(mode="after")
    def _table(self) -> TableSeg:
        if len(self.times_s) != len(self.values):
            raise ValueError(
                f"times_s has {len(self.times_s)} entries but values has {len(self.values)}"
            )
        if any(b < a for a, b in zip(self.times_s, self.times_s[1:], strict=False)):
            raise ValueError("times_s must be non-decreasing")
        return self


Segment = Annotated[
    HoldSeg | RampSeg | TrianglesSeg | SquareSeg | SineSeg | TableSeg,
    Field(discriminator="kind"),
]


@register_controller("profile")
class ProfileCfg(Strict):
    """Open-loop heating-voltage waveforms (chapter 6)."""

    start_s: Annotated[float, Field(ge=0)] = 0.0
    segments: Annotated[list[Segment], Field(min_length=1)]
    wires: list[str] | None = Field(None, description="wires driven (default: all)")

    @model_validator(mode="after")
    def _volts(self) -> ProfileCfg:
        from smarig.control.waveform import build

        w = build([s.model_dump() for s in self.segments])
        bad = [v for v in w.values if not 0.0 <= v <= 5.0]
        if bad:
            raise ValueError(f"heating voltage must stay within 0..5 V, segments reach {bad[0]:g} V")
        return self


class Recipe(Strict):
    """A whole experiment recipe."""

    mode: str | None = None
    description: str = ""
    duration_s: Annotated[float, Field(gt=0, le=86400)] = 60.0
    rig: RigCfg
    calibration: CalibrationCfg = CalibrationCfg()
    filter: FilterCfg = FilterCfg()
    interlocks: InterlockCfg = InterlockCfg()
    controller: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _filter_below_nyquist(self) -> Recipe:
        fs = self.rig.sample_rate_hz
        if not self.filter.cutoff_hz < fs / 2:
            raise ValueError(
                f"filter.cutoff_hz ({self.filter.cutoff_hz:g} Hz) must be below half the sample "
                f"rate (rig.sample_rate_hz {fs} Hz: {fs / 2:g} Hz)"
            )
        return self

    def wire_names(self) -> list[str]:
        return [w.name for w in self.rig.wires]
