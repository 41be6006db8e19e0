"""Builders of the closed-loop modes: recipe controller section -> pure controller."""

from __future__ import annotations

import csv
from pathlib import Path

from smarig.control.base import Controller
from smarig.control.displacement import DisplacementController
from smarig.control.pi import PIGains
from smarig.control.prdfc import PRDFCController, PRDFCSettings
from smarig.control.prfc import PhaseResistances, PRFCController, PRFCSettings
from smarig.control.references import Reference
from smarig.errors import RecipeError
from smarig.recipe import LoadedRecipe
from smarig.recipe.closed_loop import (
    DisplacementCfg,
    PRDFCCfg,
    PRFCCfg,
    PRFCHoldCfg,
    RefCfg,
    TrackingCfg,
    reference_of,
)


def phase_of(c: PRFCCfg | PRDFCCfg, names: list[str]) -> tuple[PhaseResistances, ...]:
    """Phase resistances in channel order (the schema checked every wire has them)."""
    out = []
    for name in names:
        p = c.phase_resistances[name]
        out.append(PhaseResistances(p.r_mf_ohm, p.r_as_ohm, p.r_af_ohm, p.r_ms_ohm,
                                    p.stroke_mm if p.stroke_mm is not None else float("nan")))
    return tuple(out)


def hold_kwargs(hold, names: list[str]) -> dict:  # noqa: ANN001 - HoldCfg
    """PRFCSettings keyword arguments of a recipe's ``hold`` section (PRFC's warm start
    and update period where the section has them)."""
    out = {
        "hold_gains": PIGains(hold.kp, hold.ki, hold.kd),
        "hold_max_duty": tuple(hold.max_duty_per_wire.get(n, hold.max_duty) for n in names),
        "hold_learn_s": hold.learn_s,
        "hold_ceiling_factor": hold.ceiling_factor,
        "hold_ramp_ohm_s": hold.ramp_ohm_s,
    }
    if isinstance(hold, PRFCHoldCfg):
        out["hold_warm_start"] = hold.warm_start
        out["hold_update_s"] = hold.update_s
    return out


def _balance_kwargs(hold, names: list[str]) -> dict:  # noqa: ANN001 - PRFCHoldCfg
    """PRFCSettings keyword arguments of the balance hold's keys."""
    return {
        "hold_mode": hold.mode,
        "hold_keep_factor": hold.keep_factor,
        "hold_balance_fraction": hold.balance_fraction,
        "hold_balance_weight": hold.balance_weight,
        "hold_first_duty": tuple(hold.first_duty_per_wire.get(n, float("nan")) for n in names),
        "hold_dither": hold.dither,
        "hold_early_ohm": hold.early_ohm,
    }


def build_prfc(c: PRFCCfg, loaded: LoadedRecipe) -> Controller:
    names = loaded.recipe.wire_names()
    h = c.heating
    order = tuple(names.index(n) for n in c.order) if c.order else ()
    settings = PRFCSettings(
        phase=phase_of(c, names),
        cycles=c.cycles,
        heat_volts=h.volts,
        max_heat_s=tuple(h.max_heat_s_of(n) for n in names),
        heat_s=tuple(h.heat_s_of(n) for n in names),
        min_heat_s=h.min_heat_s,
        smoothed_end=h.smoothed_end,
        smoothed_end_tau_s=h.smoothed_end_tau_s,
        hysteresis_ohm=c.hysteresis_ohm,
        detect_tau_s=c.detect_tau_s,
        settle_timeout_s=c.settle_timeout_s,
        martensite_fraction=c.martensite_fraction,
        flat_s=c.flat_s,
        flat_mm=c.flat_mm,
        min_cool_s=c.min_cool_s,
        max_cool_s=c.max_cool_s,
        start_s=c.start_s,
        final_hold_s=c.final_hold_s,
        max_held=c.max_held,
        dwell_s=c.dwell_s,
        order=order,
        names=tuple(names),
        **hold_kwargs(c.hold, names),
        **_balance_kwargs(c.hold, names),
    )
    return PRFCController(settings)


def read_table_csv(path: Path) -> tuple[list[float], list[float]]:
    """Points of a ``t_s,mm`` CSV reference table (a header line is allowed).

    Raises
    ------
    RecipeError
        The file is missing, a line is not two numbers, or the times decrease.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise RecipeError(f"{path}: cannot read the reference table: {exc.strerror or exc}") from None
    ts: list[float] = []
    vs: list[float] = []
    for i, row in enumerate(csv.reader(text.splitlines()), 1):
        if not row or row[0].lstrip().startswith("#"):
            continue
        try:
            t, v = float(row[0]), float(row[1])
        except (ValueError, IndexError):
            if i == 1:
                continue  # header
            raise RecipeError(f"{path}:{i}: expected two numbers 't_s,mm', got {','.join(row)!r}") from None
        if ts and t < ts[-1]:
            raise RecipeError(f"{path}:{i}: times must not decrease ({t:g} s after {ts[-1]:g} s)")
        ts.append(t)
        vs.append(v)
    if len(ts) < 2:
        raise RecipeError(f"{path}: expected at least 2 points 't_s,mm', got {len(ts)}")
    return ts, vs


def build_reference(ref: RefCfg, loaded: LoadedRecipe) -> Reference:
    """The displacement reference of a recipe's ``controller.reference`` (a table's CSV
    is found beside the recipe file)."""
    points = None
    if ref.kind == "table":
        if ref.csv is None:  # the schema requires it (closed_loop.RefCfg): a guard for mypy
            raise RecipeError("controller.reference: kind table needs csv (a t_s,mm file)")
        base = loaded.path.parent if loaded.path is not None else Path.cwd()
        points = read_table_csv(base / ref.csv)
    return reference_of(ref, points)


def build_displacement(c: DisplacementCfg, loaded: LoadedRecipe) -> Controller:
    names = loaded.recipe.wire_names()
    g = c.gains
    driven = tuple(c.wires is None or n in c.wires for n in names)
    return DisplacementController(build_reference(c.reference, loaded), PIGains(g.kp, g.ki, g.kd), len(names),
                                  driven, c.cool_s)


def build_prdfc(c: PRDFCCfg, loaded: LoadedRecipe) -> Controller:
    names = loaded.recipe.wire_names()
    order_names = c.order or names
    sizes = c.part_sizes(order_names)
    g = c.gains
    hk = hold_kwargs(c.hold, names)
    settings = PRDFCSettings(
        reference=build_reference(c.reference, loaded),
        parts_mm=tuple(sizes[n] for n in order_names),
        phase=phase_of(c, names),
        disp_gains=PIGains(g.kp, g.ki, g.kd),
        hold_gains=hk["hold_gains"],
        order=tuple(names.index(n) for n in order_names),
        handover_tol_mm=c.handover_tol_mm,
        handover_s=c.handover_s,
        approach=c.approach,
        hold_start_duty=tuple(c.hold_start_duty.get(n, float("nan"))
                              for n in names),
        hold_warm_start=c.hold_warm_start,
        stall_s=c.stall_s,
        stall_mm=c.stall_mm,
        stall_last_s=c.stall_last_s,
        hysteresis_ohm=c.hysteresis_ohm,
        detect_tau_s=c.detect_tau_s,
        settle_timeout_s=c.settle_timeout_s,
        hold_max_duty=c.hold_caps(names),
        hold_learn_s=hk["hold_learn_s"],
        hold_ceiling_factor=hk["hold_ceiling_factor"],
        hold_ramp_ohm_s=hk["hold_ramp_ohm_s"],
        cool_s=c.cool_s,
    )
    return PRDFCController(settings)


def _model_of(name: str, loaded: LoadedRecipe):  # noqa: ANN202 - WireParams
    from smarig.errors import PlantError
    from smarig.plant.params import preset

    if name.startswith("file:"):
        path = Path(name[len("file:"):]).expanduser()
        if not path.is_absolute() and not path.exists() and loaded.path is not None:
            alt = loaded.path.parent / path
            if alt.exists():
                path = alt
        name = f"file:{path}"
    try:
        return preset(name)
    except (PlantError, OSError, ValueError) as exc:
        where = str(loaded.path) if loaded.path is not None else "<recipe>"
        raise RecipeError(f"{where}: controller.model: {exc}") from None


def _tracking_cfg(loaded: LoadedRecipe) -> TrackingCfg:
    c = loaded.controller
    if not isinstance(c, TrackingCfg):
        raise RecipeError(f"mode {loaded.mode!r}: expected a tracking controller section, got "
                          f"{type(c).__name__}")
    return c


def tracking_settings(loaded: LoadedRecipe):  # noqa: ANN201 - TrackingSettings
    """The tracking controller's settings: model from ``controller.model`` (a preset or a
    fitted file), circuit and idle wires from the recipe (never from the simulator)."""
    from dataclasses import replace

    from smarig.control.tracking import ObserverGains, TrackingSettings
    from smarig.plant.params import PRESETS, RIG_PRESETS, RigParams

    c = _tracking_cfg(loaded)
    rig = loaded.recipe.rig
    names = loaded.recipe.wire_names()
    wname = c.wire or names[0]
    w = names.index(wname)
    wcfg = rig.wires[w]
    model = _model_of(c.model or f"{wcfg.preset or 'sma1'}", loaded)
    if rig.ambient_c is not None:
        model = replace(model, ambient_c=float(rig.ambient_c))
    base = RIG_PRESETS.get(wcfg.preset or "", RigParams())
    circuit = replace(base, r_shunt_ohm=wcfg.r_shunt_ohm)
    # The other wires are in series with the driven one: a preset is one wire's physics,
    # so their compliance is added; a fitted file (smarig fit models one wire, the
    # others' compliance is in its fitted stroke when its runs came from this rig) not.
    idle = 0.0
    mname = c.model or ""
    for k, other in enumerate(rig.wires):
        if k == w or mname.startswith("file:"):
            continue
        ow = PRESETS.get(other.preset or "", PRESETS["sma1"])
        idle += ow.length_m / (ow.area_m2 * ow.youngs_m_pa)
    g = c.gains
    ob = c.observer
    return TrackingSettings(
        reference=build_reference(c.reference, loaded),
        model=model,
        circuit=circuit,
        wire=w,
        n_wires=len(names),
        idle_compliance_m_n=idle,
        pulse_s=c.pulse_us * 1e-6 if rig.pulse else 0.0,
        settle_s=c.settle_s,
        period_s=1.0 / rig.sample_rate_hz,
        horizon_s=c.horizon_s,
        gains=PIGains(g.kp, g.ki, g.kd),
        observer=ObserverGains(ob.disp_gain, ob.resistance_gain, ob.max_step_k,
                               ob.ambient_tau_s, ob.ambient_max_k),
        cool_s=c.cool_s,
        preview=c.preview,
        lookahead_s=c.lookahead_s,
        switch_tol_mm=c.switch_tol_mm,
    )


def tracking_warnings(loaded: LoadedRecipe) -> list[str]:
    """The reference feasibility check of a tracking recipe, as warning lines."""
    from smarig.control.tracking import feasibility

    st = tracking_settings(loaded)
    return [x.message() for x in feasibility(st, _tracking_cfg(loaded).feasibility_tol_mm)]


def build_tracking(c: TrackingCfg, loaded: LoadedRecipe) -> Controller:
    from smarig.control.tracking import TrackingController, feasibility

    st = tracking_settings(loaded)
    ctl = TrackingController(st)
    ctl.warnings = [x.message() for x in feasibility(st, c.feasibility_tol_mm)]
    return ctl
