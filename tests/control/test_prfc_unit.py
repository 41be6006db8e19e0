"""PRFC pieces on scripted signals: hold PI units and hand-over, state machine, safety cut."""

import math

import pytest

from smarig.control import Sample
from smarig.control.hold import HoldPhase, ResistanceHold
from smarig.control.pi import PIGains
from smarig.control.prfc import PhaseResistances, PRFCController, PRFCSettings

P = PhaseResistances(r_mf_ohm=1.515, r_as_ohm=1.535, r_af_ohm=1.480, r_ms_ohm=1.470, stroke_mm=0.84)


def test_hold_output_is_counts_per_ohm_and_heats_when_r_is_above():
    h = ResistanceHold(PIGains(4000.0, 0.0), max_duty=255, ceiling_factor=0)
    h.start(1.470, 1.470, 0.0, 0.0)
    assert h.update(1.472, 0.05) == pytest.approx(4000 * 0.002)  # 8 counts for 2 mOhm above
    assert h.update(1.468, 0.10) == 0.0  # below the reference: no heat


def test_hold_integral_units_are_counts_per_ohm_second():
    h = ResistanceHold(PIGains(0.0, 500.0), max_duty=255, ceiling_factor=0)
    h.start(1.470, 1.470, 0.0, 0.0)
    out = 0.0
    for i in range(1, 41):  # 2 s at 1 mOhm above: 500 * 0.001 * 2 = 1 count
        out = h.update(1.471, i * 0.05)
    assert out == pytest.approx(1.0, rel=0.03)


def test_hold_start_is_bumpless():
    h = ResistanceHold(PIGains(4000.0, 200.0), max_duty=60, ceiling_factor=0)
    h.start(1.470, 1.473, 10.0, 37.0)
    assert h.update(1.473, 10.05) == pytest.approx(37.0, abs=0.05)


def test_hold_reference_ramps_up_from_below():
    h = ResistanceHold(PIGains(4000.0, 0.0), ramp_ohm_s=1e-3, ceiling_factor=0)
    h.start(1.470, 1.466, 0.0, 0.0, start_ohm=1.466)
    h.update(1.466, 1.0)
    assert h.reference == pytest.approx(1.467)
    h.update(1.466, 10.0)
    assert h.reference == pytest.approx(1.470)


def test_hold_learns_its_ceiling_from_the_catch():
    h = ResistanceHold(PIGains(4000.0, 0.0), max_duty=60, learn_s=2.0, ceiling_factor=1.5)
    h.start(1.470, 1.4725, 0.0, 0.0)
    for i in range(1, 41):  # 2 s at 2.5 mOhm above: 10 counts
        assert h.phase is HoldPhase.CATCH
        h.update(1.4725, i * 0.05)
    assert h.phase is HoldPhase.KEEP  # the frame at learn_s ends the catch
    assert h.ceiling == pytest.approx(15.0, rel=0.01)
    assert h.update(1.480, 2.1) == pytest.approx(15.0)  # 40 counts asked, 15 allowed


def _run(ctrl, r_of_t, t_end, dt=0.05):
    outs = []
    for i in range(int(t_end / dt) + 1):
        t = i * dt
        r = tuple(r_of_t(k, t, outs) for k in range(ctrl.n_wires))
        out = ctrl.update(Sample(t, r, r, 0.0, 3.0, (0,) * ctrl.n_wires))
        outs.append((t, out))
    return outs


def _plant(phase):
    """A caricature of the R trajectory: heating R_mf -> R_as -> below R_af in 4 s;
    off: R falls to R_ms - 6 mOhm in 5 s, then rises back to R_mf over 30 s."""
    state = {}

    def r_of_t(k, t, outs):
        p = phase[k]
        duty = outs[-1][1].duties[k] if outs else 0
        st = outs[-1][1].states[k] if outs else "martensite"
        mode = "heat" if duty == 255 else ("hold" if st == "holding" else "cool")
        last = state.get(k)
        if last is None or last[0] != mode:
            state[k] = (mode, t)
        t0 = state[k][1]
        s = t - t0
        if mode == "heat":
            if s < 1.5:
                return p.r_mf_ohm + (p.r_as_ohm - p.r_mf_ohm) * s / 1.5
            return p.r_as_ohm - (p.r_as_ohm - p.r_af_ohm + 0.002) * min(1.0, (s - 1.5) / 2.5)
        if mode == "hold":
            return p.r_ms_ohm
        lo = p.r_ms_ohm - 0.006
        if s < 5:
            return p.r_af_ohm - (p.r_af_ohm - lo) * s / 5
        return min(p.r_mf_ohm, lo + (p.r_mf_ohm - lo) * (s - 5) / 30)

    return r_of_t


def _settings(n=2, **kw):
    base = dict(phase=(P,) * n, hold_gains=PIGains(4000.0, 200.0), cycles=2, max_heat_s=(8.0,) * n,
                min_cool_s=1.0, flat_mm=1.0, flat_s=1.0)
    base.update(kw)
    return PRFCSettings(**base)


def test_two_wires_take_turns_and_release_on_the_others_r_af():
    c = PRFCController(_settings())
    _run(c, _plant((P, P)), 400)
    ev = [(e["wire"], e["kind"]) for e in c.events()]
    assert ev[:4] == [(0, "heat_on"), (0, "heat_off"), (0, "hold"), (1, "heat_on")]
    # Wire 0 is released at the very sample wire 1 reaches R_af.
    t_off1 = next(e["t_s"] for e in c.events() if e["wire"] == 1 and e["kind"] == "heat_off")
    t_rel0 = next(e["t_s"] for e in c.events() if e["wire"] == 0 and e["kind"] == "release")
    assert t_rel0 == t_off1
    assert sum(1 for w, k in ev if k == "heat_on") == 4  # 2 cycles x 2 wires
    assert sum(1 for w, k in ev if k == "release") == 4
    assert not [e for e in c.events() if e["kind"] == "cut"]


def test_never_two_wires_heating_and_at_most_max_held_held():
    c = PRFCController(_settings(n=3, cycles=2))
    outs = _run(c, _plant((P, P, P)), 600)
    for _, o in outs:
        assert sum(s == "heating" for s in o.states) <= 1
        assert sum(s in ("settling", "holding") for s in o.states) <= 1
    heat_order = [e["wire"] for e in c.events() if e["kind"] == "heat_on"]
    assert heat_order == [0, 1, 2, 0, 1, 2]
    assert outs[-1][1].done and outs[-1][1].state == "done"


@pytest.mark.parametrize("settings, reason", [
    ({"max_heat_s": (3.0, 3.0)}, "R_af not reached within 3 s"),
    ({"heat_s": (3.0, 3.0), "max_heat_s": (8.0, 8.0)}, "not contracting after its heating time of 3 s"),
], ids=["safety limit", "heating time"])
def test_a_wire_that_never_contracts_is_cut_with_the_reason(settings, reason):
    c = PRFCController(_settings(**settings))
    stuck = lambda k, t, outs: P.r_mf_ohm + 0.01  # noqa: E731 - never falls
    outs = _run(c, stuck, 20)
    cut = [e for e in c.events() if e["kind"] == "cut"]
    assert len(cut) == 1 and cut[0]["wire"] == 0
    assert cut[0]["t_s"] == pytest.approx(2.0 + 3.0, abs=0.051)
    assert reason in cut[0]["detail"]
    last = outs[-1][1]
    assert last.done and last.state == "cut" and set(last.duties) == {0}
    assert c.cut_reason.startswith(reason)


def test_heating_time_ends_heating_of_a_contracting_wire_and_releases_the_other():
    # The caricature's R crosses R_af 3.9 s into heating; a heating time of 3 s ends it
    # first (R has then fallen 60 % of the way from R_as), as a normal heat-off.
    c = PRFCController(_settings(heat_s=(3.0, 3.0)))
    _run(c, _plant((P, P)), 400)
    offs = [e for e in c.events() if e["kind"] == "heat_off"]
    ons = [e for e in c.events() if e["kind"] == "heat_on"]
    assert len(offs) == len(ons) == 4
    for on, off in zip(ons, offs, strict=True):
        assert off["t_s"] - on["t_s"] == pytest.approx(3.0, abs=0.051)
        assert off["detail"] == "heating time 3 s"
    t_off1 = offs[1]["t_s"]
    assert next(e["t_s"] for e in c.events() if e["wire"] == 0 and e["kind"] == "release") == t_off1
    assert not [e for e in c.events() if e["kind"] == "cut"]
    # Without a heating time the same wires heat until R_af (3.9 s, 4.0 with the 0.05 s frames).
    c = PRFCController(_settings())
    _run(c, _plant((P, P)), 60)
    on, off = (next(e["t_s"] for e in c.events() if e["kind"] == k) for k in ("heat_on", "heat_off"))
    assert off - on == pytest.approx(4.0, abs=0.051)


def test_output_carries_references_and_states():
    c = PRFCController(_settings())
    outs = _run(c, _plant((P, P)), 30)
    heating = [o for _, o in outs if o.states[0] == "heating"]
    assert heating and all(o.r_ref_ohm[0] == P.r_af_ohm and o.duties[0] == 255 for o in heating)
    holding = [o for _, o in outs if o.states[0] == "holding"]
    assert holding and all(o.r_ref_ohm[0] <= P.r_ms_ohm + 1e-12 for o in holding)
    assert all(math.isclose(o.r_ref_ohm[1] or P.r_af_ohm, P.r_af_ohm) or o.states[1] != "heating"
               for _, o in outs)


def test_fewer_than_two_wires_is_refused():
    with pytest.raises(ValueError, match="at least 2 wires"):
        PRFCController(_settings(n=1))


# ---------------------------------------------------------------- recipe checks

def _prfc_recipe(**controller):
    from smarig.recipe import load_recipe

    base = {
        "mode": "prfc", "duration_s": 600,
        "rig": {"wires": [{"name": "a"}, {"name": "b"}]},
        "controller": {"phase_resistances": {
            "a": {"r_mf_ohm": 1.515, "r_as_ohm": 1.535, "r_af_ohm": 1.48, "r_ms_ohm": 1.47},
            "b": {"r_mf_ohm": 1.413, "r_as_ohm": 1.445, "r_af_ohm": 1.39, "r_ms_ohm": 1.36}}},
    }
    base["controller"].update(controller)
    return load_recipe(None, data=base)


def test_recipe_needs_every_wires_phase_resistances():
    from smarig.errors import RecipeError

    with pytest.raises(RecipeError, match=r"controller.phase_resistances: no entry for wire\(s\) b"):
        _prfc_recipe(phase_resistances={"a": {"r_mf_ohm": 1.5, "r_as_ohm": 1.53, "r_af_ohm": 1.48,
                                              "r_ms_ohm": 1.47}})


def test_recipe_refuses_a_heating_limit_beyond_the_interlock_and_a_wrong_corner_order():
    from smarig.errors import RecipeError

    with pytest.raises(RecipeError, match=r"max_heat_s \(all\): 20 s reaches the interlock"):
        _prfc_recipe(heating={"max_heat_s": 20})
    with pytest.raises(RecipeError, match=r"r_as_ohm \(1.4\) must exceed r_af_ohm"):
        _prfc_recipe(phase_resistances={
            "a": {"r_mf_ohm": 1.5, "r_as_ohm": 1.4, "r_af_ohm": 1.48, "r_ms_ohm": 1.47},
            "b": {"r_mf_ohm": 1.4, "r_as_ohm": 1.44, "r_af_ohm": 1.39, "r_ms_ohm": 1.36}})


def test_recipe_heating_times_name_rig_wires_and_stay_below_the_safety_limit():
    from smarig.errors import RecipeError
    from smarig.runner.modes import build_controller

    c = build_controller(_prfc_recipe(heating={"heat_s_per_wire": {"b": 3}}))
    assert c.s.heat_s == (math.inf, 3.0)
    c = build_controller(_prfc_recipe(heating={"heat_s": 5, "heat_s_per_wire": {"b": 3}}))
    assert c.s.heat_s == (5.0, 3.0)
    with pytest.raises(RecipeError, match=r"heating.heat_s_per_wire: unknown wire\(s\) c"):
        _prfc_recipe(heating={"heat_s_per_wire": {"c": 3}})
    with pytest.raises(RecipeError, match=r"heating.heat_s a: 9 s is not below its safety limit"):
        _prfc_recipe(heating={"heat_s": 9, "max_heat_s": 8})


@pytest.mark.parametrize("section, key", [
    ("heating", "max_heat_s_per_wire"), ("hold", "max_duty_per_wire"), ("hold", "first_duty_per_wire"),
])
def test_recipe_per_wire_settings_must_name_rig_wires(section, key):
    # A misspelt wire name must not be ignored: the setting would silently not apply.
    from smarig.errors import RecipeError

    _prfc_recipe(**{section: {key: {"b": 5}}})  # a rig wire: accepted
    with pytest.raises(RecipeError, match=rf"controller.{section}.{key}: unknown wire\(s\) sma9 "
                                          r"\(rig.wires has a, b\)"):
        _prfc_recipe(**{section: {key: {"sma9": 5}}})


def test_recipe_builds_the_controller_with_units_and_warns_on_an_overheated_identification():
    from smarig.runner.modes import build_controller

    loaded = _prfc_recipe(hold={"kp": 3000, "ki": 150, "max_duty_per_wire": {"b": 11}},
                          order=["b", "a"])
    c = build_controller(loaded)
    assert c.s.hold_gains == PIGains(3000, 150, 0) and c.s.hold_max_duty == (60.0, 11.0)
    assert c.order == (1, 0) and c.s.names == ("a", "b")
    assert loaded.controller.warnings() == []
    hot = _prfc_recipe(phase_resistances={
        "a": {"r_mf_ohm": 1.515, "r_as_ohm": 1.535, "r_af_ohm": 1.465, "r_ms_ohm": 1.47},
        "b": {"r_mf_ohm": 1.413, "r_as_ohm": 1.445, "r_af_ohm": 1.39, "r_ms_ohm": 1.36}})
    assert [w for w in hot.controller.warnings() if w.startswith("a: R_ms 1.4700")]


def _hold_duty_changes(update_s):
    """Times at which a held wire's commanded duty changes, with R swinging 3 mOhm in the hold."""
    c = PRFCController(_settings(hold_update_s=update_s))
    base = _plant((P, P))

    def r_of_t(k, t, outs):
        held = outs and outs[-1][1].states[k] == "holding"
        return base(k, t, outs) + (0.003 * math.sin(2 * math.pi * t / 3.0) if held else 0.0)

    changes = []
    prev = [None, None]
    for t, o in _run(c, r_of_t, 200):
        for k in range(2):
            held = o.states[k] == "holding"
            if held and prev[k] is not None and o.duties[k] != prev[k]:
                changes.append((k, t))
            prev[k] = o.duties[k] if held else None
    return changes


def test_hold_update_s_keeps_each_commanded_hold_duty_that_long():
    every_frame = _hold_duty_changes(0.0)
    held = _hold_duty_changes(1.0)
    assert len(held) >= 10 and len(every_frame) > 3 * len(held)
    for k in range(2):
        times = [t for j, t in held if j == k]
        assert min(b - a for a, b in zip(times, times[1:], strict=False)) >= 1.0 - 1e-9
