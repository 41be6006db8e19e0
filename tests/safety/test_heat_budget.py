"""The heat budget (smarig.control.heat_budget): limits derived from the wire and the
circuit, an estimate that never runs cooler than the simulated wire, and a supervisor
that adds up repeated heating. Written against limits, not today's calibration."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from smarig.control.heat_budget import (
    Circuit,
    HeatSupervisor,
    budget_for,
    estimate_peak,
    idle_c,
    max_pulse_s,
)
from smarig.plant import Rig, fastsim
from smarig.plant.params import PRESETS, RIG_PRESETS, preset

PULSE = Circuit(pulse_fraction=1100e-6 * 20)  # the measurement pulse at 20 Hz


@pytest.mark.parametrize("latent", [False, True])
@pytest.mark.parametrize("name", sorted(PRESETS))
def test_the_estimate_never_runs_cooler_than_the_simulated_wire(name, latent):
    """Full power from the idle estimate until the budget trips: the true wire (from
    ambient, the colder start) is still below the limit, and at every step below the
    estimate, with the latent heat left out or counted on the shifted window."""
    lim = budget_for(preset(name), PULSE, latent=latent)
    rig = Rig.from_presets([name], ambient_c=lim.ambient_c, seed=1, noise=False)
    t_est, xi, dt, t = idle_c(lim), 0.0, 0.01, 0.0
    while t_est < lim.max_temp_c:
        rig.step(dt, [lim.on_fraction(255)])
        t_est, xi = lim.step(t_est, xi, 255, dt)
        t += dt
        assert rig.truth().temperature_c[0] <= t_est + 0.5
    assert t == pytest.approx(lim.max_full_s, abs=0.02)
    assert rig.truth().temperature_c[0] < lim.max_temp_c + 0.5


def _schedules(max_full_s: float) -> dict[str, list[tuple[float, float]]]:
    """(start, length) of full-power pulses: one at the budget, and partial pulses at
    short pauses (partial loops, the wire rarely back to martensite)."""
    return {
        "single": [(5.0, max_full_s)],
        "repeated": [(5.0, 0.8 * max_full_s), (25.0, 0.5 * max_full_s), (40.0, 0.6 * max_full_s),
                     (70.0, 0.7 * max_full_s), (100.0, 0.4 * max_full_s)],
    }


@pytest.mark.parametrize(
    "name, mean_k, hot_k, peak_k",
    # how far the estimate may lag (K): the wire's mean anywhere, its hottest node above
    # 80 °C, the hottest node's peak against the estimate's. The lumped wires are one
    # temperature; a node wire's late-transforming nodes stay martensite longer and get
    # more of the current's heat, and its partial loops give their heat back hotter
    # than the estimate's major loop (docs/operating.md, section 9).
    [("sma1", 2.0, 0.5, 0.0), ("sma2", 2.0, 0.5, 0.0),
     ("sma1_nodes", 2.5, 3.5, 2.0), ("sma2_nodes", 2.5, 5.0, 2.0)],
)
def test_with_latent_heat_the_estimate_follows_the_simulated_wire(name, mean_k, hot_k, peak_k):
    """The latent heat counted on the shifted major loop (the runner's estimate for a
    wire with a preset) against the simulated wire settled with the pulse, over a pulse
    at the budget and over repeated partial pulses."""
    lim = budget_for(preset(name), PULSE, latent=True)
    dt = 0.05
    t = np.arange(int(160 / dt)) * dt
    for label, pulses in _schedules(lim.max_full_s).items():
        duty = np.zeros((t.size, 1))
        for t0, length in pulses:
            duty[(t >= t0) & (t < t0 + length), 0] = 1.0
        run = fastsim.run([preset(name)], RIG_PRESETS["sma1"], duty)
        est, t_c, xi = np.empty(t.size), idle_c(lim), 0.0
        for i in range(t.size):
            t_c, xi = lim.step(t_c, xi, 255.0 * duty[i, 0], dt)
            est[i] = t_c
        hot = run.t_max_c[:, 0] > 80.0
        assert np.all(est >= run.temperature_c[:, 0] - mean_k), label
        assert np.all(est[hot] >= run.t_max_c[hot, 0] - hot_k), label
        assert run.t_max_c[:, 0].max() <= est.max() + peak_k, label
        assert run.temperature_c[:, 0].max() <= est.max() + 0.5, label


def test_the_latent_heat_lengthens_the_budget_by_about_its_share_of_the_heat():
    """4.3 J of latent heat is about 29 K of a 0.15 J/K wire: at 25 K/s of full power
    about a second more, and never more than the heat it stands for."""
    w = preset("sma1")
    off, on = budget_for(w, PULSE), budget_for(w, PULSE, latent=True)
    assert on.latent_j == pytest.approx(w.latent_heat_j_kg * w.mass_kg)
    assert off.latent_j == 0.0
    extra_j = (on.max_full_s - off.max_full_s) * on.full_power_w
    assert 0.5 * on.latent_j < extra_j < 2.0 * on.latent_j


def test_the_idle_estimate_is_the_pulse_steady_state_even_for_a_tiny_fitted_slope():
    """h(T) = h0 + k (T - T_amb) with k = 1e-17 (a fit at its bound) gives the same idle
    temperature as k = 0; the quadratic's textbook root used to return ambient."""
    w = replace(preset("sma1"), h_slope_w_m2k2=0.0)
    lim0 = budget_for(w, PULSE)
    lim1 = budget_for(replace(w, h_slope_w_m2k2=1e-17), PULSE)
    expect = lim0.ambient_c + lim0.power_w(0) / (w.h0_w_m2k * w.surface_m2)
    assert idle_c(lim0) == pytest.approx(expect, rel=1e-12)
    assert idle_c(lim1) == pytest.approx(expect, rel=1e-9)
    assert idle_c(lim0) > lim0.ambient_c + 3.0  # the pulse warms an idle wire by several K
    assert idle_c(budget_for(w, Circuit())) == pytest.approx(lim0.ambient_c)


@pytest.mark.parametrize("name, heat_s", [("sma1", 5.0), ("sma2", 3.0)])
def test_the_thesis_pulses_fit_with_headroom(name, heat_s):
    lim = budget_for(preset(name), PULSE, latent=True)  # as the runner builds it for a preset
    assert lim.max_full_s > heat_s * 1.15  # the documented headroom: about 1 s at 5 V
    peak, _, trip = estimate_peak(lim, lambda t: 255 if t < heat_s else 0, heat_s + 30)
    assert trip is None and peak < lim.max_temp_c


def test_limits_follow_the_wire_and_the_circuit():
    base = budget_for(preset("sma1"), PULSE)
    better_cooled = budget_for(replace(preset("sma1"), h0_w_m2k=2 * preset("sma1").h0_w_m2k), PULSE)
    thinner = budget_for(replace(preset("sma1"), diameter_m=0.8 * preset("sma1").diameter_m), PULSE)
    bigger_shunt = budget_for(preset("sma1"), replace(PULSE, r_shunt_ohm=3.0))
    warmer = budget_for(preset("sma1"), PULSE, ambient_c=35.0)
    assert better_cooled.max_full_s > base.max_full_s
    assert better_cooled.max_steady_duty > base.max_steady_duty
    assert thinner.max_full_s < base.max_full_s
    assert bigger_shunt.max_full_s > base.max_full_s  # less current, less heat
    assert warmer.max_full_s < base.max_full_s
    assert max_pulse_s(base, base.max_steady_duty) == math.inf
    assert max_pulse_s(base, 200) > base.max_full_s


def test_the_supervisor_adds_up_repeated_pulses_and_forgets_once_cold():
    lim = budget_for(preset("sma1"), PULSE)
    on = 0.8 * lim.max_full_s  # each pulse alone fits

    def run(period_s, cycles):
        sup = HeatSupervisor([lim], ["sma1"])
        t, dt = 0.0, 0.05
        while t < period_s * cycles:
            d = 255 if (t % period_s) < on else 0
            t += dt
            trip = sup.update(t, [d], [math.nan])
            if trip:
                return t, trip
        return None, sup.peaks_c[0]

    t_trip, why = run(on + 1.0, 5)  # barely a pause: the heat adds up
    assert t_trip is not None and "heat_budget: sma1" in why
    t_trip, peak = run(60.0, 3)  # a minute between pulses: the wire is cold again
    assert t_trip is None and peak < lim.max_temp_c


def test_a_disabled_wire_is_not_supervised_and_the_other_still_is():
    lim = budget_for(preset("sma2"), PULSE)
    sup = HeatSupervisor([None, lim], ["a", "b"])
    trips = [sup.update(0.05 * i, [255, 255], [math.nan, math.nan]) for i in range(200)]
    assert math.isnan(sup.temps_c[0])
    assert any(t and "heat_budget: b" in t for t in trips)


def test_the_supervisor_loads_its_compiled_update_when_built_not_at_the_first_frame():
    # The first call of a numba dispatcher loads (or compiles) it: 0.25 s with the cache,
    # seconds without. Built before the run, the supervisor has paid that already, and
    # its warm-up leaves the estimate as it was. In a fresh process, so that no earlier
    # test has loaded the kernel.
    import subprocess
    import sys

    from smarig.control import heat_kernel

    if not heat_kernel.COMPILED:
        pytest.skip("numba is off: nothing to load")
    code = (
        "from smarig.control import heat_kernel as hk\n"
        "from smarig.control.heat_budget import Circuit, HeatSupervisor, budget_for, idle_c\n"
        "from smarig.plant.params import preset\n"
        f"lim = budget_for(preset('sma1'), Circuit(pulse_fraction={PULSE.pulse_fraction!r}))\n"
        "for n, fn in ((2, hk.supervise3), (3, hk.supervise)):\n"
        "    assert not fn.signatures\n"
        "    sup = HeatSupervisor([lim] * n, ['w'] * n)\n"
        "    assert fn.signatures, n\n"
        "    assert sup.temps_c == [idle_c(lim)] * n and sup.fractions == [0.0] * n\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


def test_limits_must_be_finite_and_above_ambient():
    with pytest.raises(ValueError, match="above ambient"):
        budget_for(preset("sma1"), PULSE, max_temp_c=20.0)
    with pytest.raises(ValueError):
        budget_for(preset("sma1"), PULSE, max_temp_c=math.inf)


class _Reference:
    """HeatSupervisor as first written, on HeatLimits.step (step_c's numbers without latent
    heat), with its state in plain lists: the estimate, then the one-interval look-ahead on
    every heated wire."""

    def __init__(self, limits):
        self.limits = limits
        self.temps_c = [idle_c(lim) for lim in limits]
        self.peaks_c = list(self.temps_c)
        self.fractions = [0.0] * len(limits)
        self._t = None

    def update(self, t_s, duties, r_ohm):
        prev, self._t = self._t, t_s
        if prev is None or not t_s > prev:
            return None
        dt, trip = t_s - prev, None
        for k, lim in enumerate(self.limits):
            r, d = r_ohm[k], float(duties[k])
            t_c, xi = lim.step(self.temps_c[k], self.fractions[k], d, dt, r)
            self.temps_c[k], self.fractions[k] = t_c, xi
            self.peaks_c[k] = max(self.peaks_c[k], t_c)
            if trip is None and (t_c >= lim.max_temp_c or (
                    d > 0 and lim.step(t_c, xi, d, dt, r)[0] >= lim.max_temp_c)):
                trip = k
        return trip


@pytest.mark.parametrize("n_wires", [2, 3])
@pytest.mark.parametrize("latent", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_supervisor_is_its_reference_to_the_last_bit(seed, latent, n_wires):
    """The supervisor's compiled update (constants read once, the look-ahead skipped
    where it cannot reach the limit) gives the estimates and the trip frame of the plain
    step / step_c form exactly, through long heating up to the trip, cooling and jittered
    frames, with the latent heat left out and counted."""
    import random

    rnd = random.Random(seed)
    lims = [budget_for(preset("sma1"), PULSE, latent=latent),
            budget_for(preset("sma2"), PULSE, ambient_c=30.0, latent=latent),
            budget_for(preset("sma2"), PULSE, ambient_c=18.0, latent=latent)][:n_wires]
    fast, ref = HeatSupervisor(lims, ["a", "b", "c"][:n_wires]), _Reference(lims)
    t, trips = 0.0, 0
    moved, before = set(), list(fast.fractions)
    for i in range(6000):
        t += rnd.choice([0.05, 0.05, 0.049, 0.051, 0.1])  # device ms steps, as the clock gives
        heat = (i // 300) % 2 == 0
        duties = [rnd.choice([255, 200]) if heat else 0, rnd.choice([0, 40, 255]),
                  rnd.choice([0, 255])][:n_wires]
        r = [rnd.uniform(3.0, 5.0) if rnd.random() > 0.05 else math.nan, rnd.uniform(3.0, 5.0),
             rnd.uniform(3.0, 5.0)][:n_wires]
        got, want = fast.update(t, duties, r), ref.update(t, duties, r)
        assert fast.temps_c == ref.temps_c and fast.peaks_c == ref.peaks_c
        assert fast.fractions == ref.fractions
        moved.update((x > x0) - (x < x0) for x, x0 in zip(fast.fractions, before, strict=True))
        before = list(fast.fractions)
        assert (got is None) == (want is None)
        if got is not None:
            trips += 1
            assert got.startswith(f"interlock heat_budget: {'abc'[want]} estimated at ")
    assert trips > 0  # the sequence reached the limit, so the look-ahead's trips were compared
    if latent:  # the fractions moved both ways: both branches of the latent heat were run
        assert {1, -1} <= moved


def test_the_compiled_wire_update_is_its_python_source_to_the_last_bit():
    """smarig.control.heat_kernel.wire_update compiled and as plain Python (its py_func)
    agree exactly: powers, substeps, both latent branches, the bound and the look-ahead."""
    import random

    from smarig.control import heat_kernel

    if not heat_kernel.COMPILED:
        pytest.skip("numba is off: wire_update is its Python source")
    rnd = random.Random(7)
    consts = [HeatSupervisor._wire_consts(budget_for(preset(name), PULSE, latent=latent))
              for name in ("sma1", "sma2") for latent in (False, True)]
    n_latent = 0
    for _ in range(20000):
        c = rnd.choice(consts)
        t_c = rnd.uniform(15.0, 130.0)
        xi = rnd.choice([0.0, 1.0, rnd.random()])
        d = float(rnd.choice([0, 0, 40, 128, 255, 300, -5]))
        r = rnd.choice([math.nan, rnd.uniform(2.5, 6.0)])
        dt = rnd.choice([0.05, 0.049, 0.051, 0.1, 0.3])
        n_sub = max(1, math.ceil(dt / 0.05))
        args = (t_c, xi, d, r, dt, n_sub, dt / n_sub, rnd.random() < 0.8, *c)
        got, want = heat_kernel.wire_update(*args), heat_kernel.wire_update.py_func(*args)
        assert got == want, args
        n_latent += c[14] > 0.0 and got[1] != xi
    assert n_latent > 100  # the latent branches moved the fraction
