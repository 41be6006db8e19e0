"""Builders of the closed-loop modes: recipe controller section -> pure controller."""

from __future__ import annotations

from smarig.control.base import Controller
from smarig.control.pi import PIGains
from smarig.control.prfc import PhaseResistances, PRFCController, PRFCSettings
from smarig.recipe import LoadedRecipe
from smarig.runner.modes import register_mode


def phase_of(loaded: LoadedRecipe) -> tuple[PhaseResistances, ...]:
    """Phase resistances in channel order (the schema checked every wire has them)."""
    c = loaded.controller
    out = []
    for name in loaded.recipe.wire_names():
        p = c.phase_resistances[name]  # type: ignore[attr-defined]
        out.append(PhaseResistances(p.r_mf_ohm, p.r_as_ohm, p.r_af_ohm, p.r_ms_ohm,
                                    p.stroke_mm if p.stroke_mm is not None else float("nan")))
    return tuple(out)


def hold_kwargs(hold, names: list[str]) -> dict:  # noqa: ANN001 - HoldCfg
    """PRFCSettings keyword arguments of a recipe's ``hold`` section."""
    return {
        "hold_gains": PIGains(hold.kp, hold.ki, hold.kd),
        "hold_max_duty": tuple(hold.max_duty_per_wire.get(n, hold.max_duty) for n in names),
        "hold_learn_s": hold.learn_s,
        "hold_ceiling_factor": hold.ceiling_factor,
        "hold_ramp_ohm_s": hold.ramp_ohm_s,
        "keep_gains": PIGains(hold.keep.kp, hold.keep.ki, hold.keep.kd) if hold.keep else None,
        "keep_margin_ohm": hold.keep_margin_ohm,
        "warm_start": hold.warm_start,
        "hold_update_s": hold.update_s,
    }


@register_mode("prfc")
def _prfc(loaded: LoadedRecipe) -> Controller:
    c = loaded.controller
    names = loaded.recipe.wire_names()
    h = c.heating  # type: ignore[attr-defined]
    order = tuple(names.index(n) for n in c.order) if c.order else ()  # type: ignore[attr-defined]
    settings = PRFCSettings(
        phase=phase_of(loaded),
        cycles=c.cycles,  # type: ignore[attr-defined]
        heat_volts=h.volts,
        max_heat_s=tuple(h.max_heat_s_per_wire.get(n, h.max_heat_s) for n in names),
        min_heat_s=h.min_heat_s,
        hysteresis_ohm=c.hysteresis_ohm,  # type: ignore[attr-defined]
        detect_tau_s=c.detect_tau_s,  # type: ignore[attr-defined]
        settle_timeout_s=c.settle_timeout_s,  # type: ignore[attr-defined]
        martensite_fraction=c.martensite_fraction,  # type: ignore[attr-defined]
        flat_s=c.flat_s,  # type: ignore[attr-defined]
        flat_mm=c.flat_mm,  # type: ignore[attr-defined]
        min_cool_s=c.min_cool_s,  # type: ignore[attr-defined]
        max_cool_s=c.max_cool_s,  # type: ignore[attr-defined]
        start_s=c.start_s,  # type: ignore[attr-defined]
        final_hold_s=c.final_hold_s,  # type: ignore[attr-defined]
        max_held=c.max_held,  # type: ignore[attr-defined]
        dwell_s=c.dwell_s,  # type: ignore[attr-defined]
        order=order,
        names=tuple(names),
        **hold_kwargs(c.hold, names),  # type: ignore[attr-defined]
    )
    return PRFCController(settings)
