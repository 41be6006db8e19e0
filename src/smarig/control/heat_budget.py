"""Per-wire heat budget: an overheat supervisor that needs no thermometer.

The rig has no temperature sensor, so the supervisor keeps a conservative
estimate of each wire's temperature from what it knows for sure: the duty it
commands (and the duty the device echoes), the circuit, and the wire's
thermal constants. The estimate is the lumped heat balance

    C dT/dt + L m dxi/dt = P(duty, R) - h(T) A_s (T - T_amb)

The latent heat L m of the transformation is counted only for a wire whose
transformation temperatures are known (a preset or a fitted ``file:`` wire;
``latent=True``), on the major loop of its own temperatures widened by
``LATENT_MARGIN_K`` plus the wire's spread of transformation temperatures: on
heating the estimate's wire absorbs the heat over As + m .. Af + m, i.e. after
every part of the wire (its sensible part rises first); on cooling it gives it
back over Mf - m .. Ms + m. For a wire of unknown temperatures (no preset) the
latent heat is left out, which makes the estimate rise faster than any wire
does (the heat that transforms the wire is counted as if it warmed it). Against
the simulated wires (tests/safety/test_heat_budget.py) the estimate's peak is
at least the wire's mean temperature's, and a node wire's hottest node may run
a few kelvin ahead of it (docs/operating.md, section 9), so the budget trips
with the wire at its limit to within those few kelvin. The estimate is the
"energy since the wire was last cold": it rises with every joule sent in and leaks away as the wire cools, so repeated
pulses, a long pulse at a lower duty and a closed loop that keeps heating are
all covered by the same number, in every mode.

Heating power uses the wire's tap-to-tap resistance: the larger of the measured
(filtered) resistance and the wire's nominal hottest resistance, since at these
circuit values more resistance means more heat (conservative either way).

API (used by the runner and by ``smarig validate``; commissioning uses it to
size pulses)::

    limits = budget_for(wire_params, Circuit(r_shunt_ohm=1.1), max_temp_c=120)
    limits.max_full_s         # longest full-power pulse from the idle wire, s
    max_pulse_s(limits, 128)  # longest pulse at duty 128/255 from the idle wire, s
    sup = HeatSupervisor([limits])
    trip = sup.update(t_s, duties_heating, r_ohm)   # None or a reason
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

from smarig.plant.params import WireParams
from smarig.types import PWM_MAX, SUPPLY_V

__all__ = [
    "DEFAULT_MAX_TEMP_C",
    "LATENT_MARGIN_K",
    "Circuit",
    "HeatLimits",
    "HeatSupervisor",
    "budget_for",
    "estimate_peak",
    "idle_c",
    "max_pulse_s",
]

#: Default estimated-temperature limit, °C: far below where NiTi loses its
#: training (around 150-200 °C for these wires), above the thesis's pulses.
DEFAULT_MAX_TEMP_C = 120.0
#: Widening of the estimate's transformation window beyond the wire's, K (see above).
LATENT_MARGIN_K = 5.0
_SUBSTEP_S = 0.05  # longest integration step of the estimate (tau is ~15 s)
_DUTY_TOP = float(PWM_MAX)


@dataclass(frozen=True)
class Circuit:
    """The heating circuit of one wire: supply -> wire -> shunt -> MOSFET -> ground.

    Attributes
    ----------
    supply_v : float, V
    r_shunt_ohm, r_ds_on_ohm, r_series_ohm : float, ohm
    pulse_fraction : float
        Extra MOSFET on-time of the measurement pulse, as a fraction of a
        sample period (``n_wires * 1100 µs * rate``, per wire ``1100 µs * rate``).
    """

    supply_v: float = SUPPLY_V
    r_shunt_ohm: float = 1.1
    r_ds_on_ohm: float = 0.08
    r_series_ohm: float = 0.0
    pulse_fraction: float = 0.0

    def power_w(self, wire: WireParams, r_ohm: float, on_fraction: float) -> float:
        """Joule power into the active wire at tap-to-tap ``r_ohm`` and MOSFET on-fraction, W."""
        i = self.supply_v / (r_ohm + self.r_shunt_ohm + self.r_ds_on_ohm + self.r_series_ohm)
        return on_fraction * i * i * max(r_ohm - wire.r_lead_ohm, 0.0)


@dataclass(frozen=True)
class HeatLimits:
    """The heat budget of one wire (see :func:`budget_for`).

    Attributes
    ----------
    wire : WireParams
        The wire's constants, with the budget's ambient.
    circuit : Circuit
    max_temp_c : float, °C
        Limit on the estimated temperature.
    ambient_c : float, °C
    r_hot_ohm : float, ohm
        Nominal tap-to-tap resistance used for the power (hottest case).
    full_power_w : float, W
        Joule power at duty 255 (with the pulse) at ``r_hot_ohm``.
    steady_full_c : float, °C
        Estimated steady temperature at duty 255.
    max_full_s : float, s
        Longest full-power pulse from the idle wire (:func:`idle_c`) before the estimate reaches the
        limit (``inf`` if full power never gets there).
    max_steady_duty : int
        Highest constant duty (0..255) whose steady estimate stays below the limit.
    energy_j : float, J
        Heat the wire may hold above ambient: ``C (max_temp - ambient)``.
    latent_j : float, J
        Latent heat of the whole transformation the estimate counts (0: left out).
    """

    wire: WireParams
    circuit: Circuit
    max_temp_c: float
    ambient_c: float
    r_hot_ohm: float
    full_power_w: float
    steady_full_c: float
    max_full_s: float
    max_steady_duty: int
    energy_j: float
    latent_j: float = 0.0

    @cached_property
    def _k(self) -> tuple[float, ...]:
        """The constants of :meth:`power_w` and :meth:`step_c`, read once (the wire's are
        properties computed on every access)."""
        w, c = self.wire, self.circuit
        cap, h0, hs, area = w.heat_capacity_j_k, w.h0_w_m2k, w.h_slope_w_m2k2, w.surface_m2
        # whether HeatSupervisor.update may bound its look-ahead (see there)
        bound = hs >= 0.0 and h0 > 0.0 and area > 0.0 and cap > 0.0 and (
            _SUBSTEP_S * h0 * area / cap <= 0.5)
        return (cap, h0, hs, 0.5 * h0, area, w.ambient_c, self.r_hot_ohm, c.supply_v,
                c.r_shunt_ohm, c.r_ds_on_ohm, c.r_series_ohm, c.pulse_fraction, w.r_lead_ohm,
                bound)  # fmt: skip

    def on_fraction(self, duty: float) -> float:
        d = min(max(duty, 0.0), float(PWM_MAX)) / PWM_MAX
        return d + (1.0 - d) * self.circuit.pulse_fraction

    def power_w(self, duty: float, r_ohm: float = math.nan) -> float:
        """Joule power (W) at ``duty`` (0..255) and measured ``r_ohm`` (the larger of it
        and ``r_hot_ohm``; nan: ``r_hot_ohm``): :meth:`Circuit.power_w`, written out."""
        # max(a, b) and min(a, b) as the builtins compute them (b if b > a else a), inline
        k = self._k
        r_hot = k[6]
        r = r_hot if not math.isfinite(r_ohm) else (r_hot if r_hot > r_ohm else r_ohm)
        d = 0.0 if 0.0 > duty else duty
        d = (_DUTY_TOP if _DUTY_TOP < d else d) / PWM_MAX
        f = d + (1.0 - d) * k[11]
        i = k[7] / (r + k[8] + k[9] + k[10])
        lead = r - k[12]
        return f * i * i * (0.0 if 0.0 > lead else lead)

    def step_c(self, t_c: float, duty: float, dt_s: float, r_ohm: float = math.nan) -> float:
        """The estimate after ``dt_s`` at ``duty`` from ``t_c`` (°C)."""
        return self.advance_c(t_c, self.power_w(duty, r_ohm), dt_s)

    def advance_c(self, t_c: float, p_w: float, dt_s: float) -> float:
        """The estimate after ``dt_s`` at constant heating power ``p_w`` from ``t_c`` (°C):
        substeps of at most 50 ms of ``C dT/dt = P - h(T) A_s (T - T_amb)``, h(T) =
        h0 + k (T - T_amb) and never below h0 / 2."""
        c, h0, hs, hmin, area, amb = self._k[:6]
        n = max(1, math.ceil(dt_s / _SUBSTEP_S))
        h = dt_s / n
        for _ in range(n):
            hh = h0 + hs * (t_c - amb)
            if hmin > hh:  # max(hh, hmin)
                hh = hmin
            t_c += h * (p_w - hh * area * (t_c - amb)) / c
        return t_c


    def step(self, t_c: float, xi: float, duty: float, dt_s: float,
             r_ohm: float = math.nan) -> tuple[float, float]:
        """The estimate ``(T °C, austenite fraction)`` after ``dt_s`` at ``duty``; without
        latent heat (``latent_j`` 0) the fraction stays as given and T is :meth:`step_c`'s."""
        p = self.power_w(duty, r_ohm)
        if self.latent_j <= 0.0:
            return self.advance_c(t_c, p, dt_s), xi
        return self.advance_latent(t_c, xi, p, dt_s)

    def advance_latent(self, t_c: float, xi: float, p_w: float, dt_s: float
                       ) -> tuple[float, float]:
        """:meth:`advance_c` with the latent heat on the widened major loop (module
        docstring): on heating xi = max(xi, xi_h(T)) over As + m .. Af + m, on cooling
        xi = min(xi, xi_c(T)) over Mf - m .. Ms + m, m = ``LATENT_MARGIN_K`` + the wire's
        spread; the heat of each substep split by the branch's slope."""
        c, h0, hs, hmin, area, amb = self._k[:6]
        h_lo, h_hi, c_lo, c_hi = self._windows
        return latent_steps(t_c, xi, p_w, dt_s, c, h0, hs, hmin, area, amb, self.latent_j,
                            h_lo, h_hi, c_lo, c_hi)

    @cached_property
    def _windows(self) -> tuple[float, float, float, float]:
        """(heating lo, hi, cooling lo, hi) of the estimate's latent heat, °C."""
        w = self.wire
        m = LATENT_MARGIN_K + w.ttr_spread_k
        return w.as_c + m, w.af_c + m, w.mf_c - m, w.ms_c + m


def latent_steps(t_c: float, xi: float, p_w: float, dt_s: float, c: float, h0: float,
                 hs: float, hmin: float, area: float, amb: float, lat: float, h_lo: float,
                 h_hi: float, c_lo: float, c_hi: float) -> tuple[float, float]:
    """:meth:`HeatLimits.advance_latent` on plain numbers: ``(T °C, fraction)`` after
    ``dt_s`` at heating power ``p_w`` (W), the heating branch over ``h_lo .. h_hi``, the
    cooling branch over ``c_lo .. c_hi`` (°C), latent heat ``lat`` (J).

    The one source of this step: :mod:`smarig.control.heat_kernel` compiles this very
    function for the per-frame estimate, so it calls no other Python function (the
    branch's fraction 0.5 (1 - cos(pi x)), x = (T - lo) / (hi - lo), and its slope are
    written out)."""
    n = max(1, math.ceil(dt_s / _SUBSTEP_S))
    h = dt_s / n
    for _ in range(n):
        hh = h0 + hs * (t_c - amb)
        if hmin > hh:
            hh = hmin
        de = h * (p_w - hh * area * (t_c - amb))
        # outside its branch's window, or with nothing left to transform, a substep is
        # sensible heat only: the same numbers without the branch's cosines
        t1 = t_c + de / c
        heating = de >= 0.0
        if (xi >= 1.0 or t1 <= h_lo) if heating else (xi <= 0.0 or t1 >= c_hi):
            t_c = t1
            continue
        if heating:
            lo = h_lo
            hi = h_hi
        else:
            lo = c_lo
            hi = c_hi
        # the branch's fraction at t_c; the heat splits by its slope where the fraction
        # is on the branch (heating: the branch at or above xi, cooling: at or below)
        x = (t_c - lo) / (hi - lo)
        f = 0.0 if x <= 0.0 else (1.0 if x >= 1.0 else 0.5 * (1.0 - math.cos(math.pi * x)))
        on = (xi < 1.0 and f >= xi) if heating else (xi > 0.0 and f <= xi)
        s = (0.0 if x <= 0.0 or x >= 1.0 else 0.5 * math.pi * math.sin(math.pi * x) / (hi - lo)
             ) if on else 0.0
        t_c += de / (c + lat * s)
        x = (t_c - lo) / (hi - lo)
        f = 0.0 if x <= 0.0 else (1.0 if x >= 1.0 else 0.5 * (1.0 - math.cos(math.pi * x)))
        if heating:
            xi = f if f > xi else xi
        else:
            xi = f if f < xi else xi
    return t_c, xi


def _with_ambient(wire: WireParams, ambient_c: float) -> WireParams:
    from dataclasses import replace

    return replace(wire, ambient_c=ambient_c)


# The estimate's own heat balance: one lumped wire with the wire's convection
# h(T) = h0 + k (T - T_amb) (never below h0 / 2) over its whole surface, no
# conduction to the clamps, the latent heat (if counted) on a widened major loop.
# The simulated plant is more detailed (nodes, clamps, loop memory); the module
# docstring says how far apart the two are measured to be.


def _steady_c(limits_like: HeatLimits, duty: float) -> float:
    """Temperature (°C) where the duty's constant power balances the loss."""
    w = _with_ambient(limits_like.wire, limits_like.ambient_c)
    p = limits_like.power_w(duty)
    a, h0, k = w.surface_m2, w.h0_w_m2k, w.h_slope_w_m2k2
    # k a x^2 + h0 a x - P = 0, x = T - T_amb; the root in the form that stays exact as
    # k -> 0 (the textbook form cancels catastrophically for a tiny fitted slope)
    return w.ambient_c + 2.0 * p / (h0 * a + ((h0 * a) ** 2 + 4.0 * k * a * p) ** 0.5)


def idle_c(limits: HeatLimits) -> float:
    """Where the estimate starts: the steady temperature of an idle wire (duty 0, the
    measurement pulse only; ambient without it), °C. A bench that has been
    streaming holds its wires there, and a hotter start is the safe side."""
    return _steady_c(limits, 0.0)


def budget_for(
    wire: WireParams,
    circuit: Circuit | None = None,
    max_temp_c: float = DEFAULT_MAX_TEMP_C,
    ambient_c: float | None = None,
    latent: bool = False,
) -> HeatLimits:
    """The heat budget of ``wire`` (a preset, a ``file:`` preset or an identified wire)
    in ``circuit``, limited to an estimated ``max_temp_c``; ``latent``: count the
    latent heat on the wire's own transformation temperatures (module docstring).

    Raises
    ------
    ValueError
        When the limit is not above ambient or not finite.
    """
    circuit = circuit or Circuit()
    amb = wire.ambient_c if ambient_c is None else float(ambient_c)
    if not (math.isfinite(max_temp_c) and math.isfinite(amb)) or max_temp_c <= amb:
        raise ValueError(f"heat budget: max_temp_c ({max_temp_c}) must be finite and above "
                         f"ambient ({amb} °C)")
    if amb != wire.ambient_c:
        wire = _with_ambient(wire, amb)
    r_hot = max(
        wire.r_m_ohm + wire.r_m_slope_ohm_k * (max_temp_c - wire.r_ref_c),
        wire.r_a_ohm + wire.r_a_slope_ohm_k * (max_temp_c - wire.r_ref_c),
        wire.r_m_ohm,
        wire.r_a_ohm,
    )
    c = wire.heat_capacity_j_k
    lat = wire.latent_heat_j_kg * wire.mass_kg if latent else 0.0
    base = HeatLimits(wire, circuit, float(max_temp_c), amb, r_hot, 0.0, 0.0, math.inf, PWM_MAX,
                      c * (max_temp_c - amb), lat)
    full_w = base.power_w(PWM_MAX)
    steady_full = _steady_c(base, PWM_MAX)
    lo, hi = 0, PWM_MAX  # highest duty with a steady estimate below the limit
    if steady_full < max_temp_c:
        lo = PWM_MAX
    else:
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if _steady_c(base, mid) < max_temp_c:
                lo = mid
            else:
                hi = mid - 1
    limits = HeatLimits(wire, circuit, float(max_temp_c), amb, r_hot, full_w, steady_full,
                        math.inf, lo, c * (max_temp_c - amb), lat)
    return HeatLimits(wire, circuit, float(max_temp_c), amb, r_hot, full_w, steady_full,
                      max_pulse_s(limits, PWM_MAX), lo, c * (max_temp_c - amb), lat)


def max_pulse_s(limits: HeatLimits, duty: float = PWM_MAX, start_c: float | None = None,
                dt_s: float = 0.01) -> float:
    """Longest pulse at ``duty`` (0..255) from ``start_c`` (default: the idle wire,
    :func:`idle_c`) before the
    estimate reaches the limit, s (``inf`` when the steady estimate stays below it)."""
    t_c = idle_c(limits) if start_c is None else start_c
    # from a warm start the wire may already be austenite: no latent heat left to absorb
    xi = 0.0 if start_c is None or start_c <= limits.wire.mf_c else 1.0
    if t_c >= limits.max_temp_c:
        return 0.0
    if _steady_c(limits, duty) < limits.max_temp_c:
        return math.inf
    t = 0.0
    while t_c < limits.max_temp_c:
        t_c, xi = limits.step(t_c, xi, duty, dt_s)
        t += dt_s
    return round(t, 3)


def estimate_peak(limits: HeatLimits, duty_at: Callable[[float], float], t_end_s: float,
                  dt_s: float = 0.05) -> tuple[float, float, float | None]:
    """Run the estimate over a duty schedule ``duty_at(t)`` (0..255) from the idle wire.

    Returns
    -------
    (peak_c, t_peak_s, t_trip_s)
        Estimated peak, its time, and when the budget would trip (None: never).
    """
    t_c, xi = idle_c(limits), 0.0
    peak, t_peak, trip = t_c, 0.0, None
    n = int(math.ceil(t_end_s / dt_s))
    for i in range(n):
        t_c, xi = limits.step(t_c, xi, duty_at(i * dt_s), dt_s)
        if t_c > peak:
            peak, t_peak = t_c, (i + 1) * dt_s
        if trip is None and t_c >= limits.max_temp_c:
            trip = (i + 1) * dt_s
    return peak, t_peak, trip


class HeatSupervisor:
    """The heat budget of every wire, updated once per frame.

    Parameters
    ----------
    limits : sequence of HeatLimits or None
        One per wire; None: that wire's budget is disabled (an explicit recipe key).
    names : sequence of str
        Wire names, for messages.

    Attributes
    ----------
    temps_c, fractions, peaks_c : list of float
        The estimates, their austenite fractions and their peaks per wire (copies: the
        state itself is an array the compiled update works in).
    """

    def __init__(self, limits: Sequence[HeatLimits | None], names: Sequence[str]) -> None:
        import numpy as np

        from smarig.control import heat_kernel

        self.limits = list(limits)
        self.names = list(names)
        n = len(self.limits)
        # per wire: estimate, fraction, peak (the compiled update's state, in place)
        self._st = np.zeros((n, 3))
        self._kk = np.zeros((n, heat_kernel.NK))  # per wire: on, then wire_update's constants
        self._x = np.zeros(2 * n)  # per wire: this frame's duty and resistance
        for k, lim in enumerate(self.limits):
            t_c = idle_c(lim) if lim else math.nan
            self._st[k] = (t_c, 0.0, t_c)
            if lim is not None:
                self._kk[k, heat_kernel.K_ON] = 1.0
                self._kk[k, 1:] = self._wire_consts(lim)
        self._on = [k for k, lim in enumerate(self.limits) if lim is not None]
        self._t: float | None = None
        self._kernel = heat_kernel
        self._fn = heat_kernel.supervise3  # two wires (the common rig)
        self._fn_any = heat_kernel.supervise  # any number
        self._two = n == 2
        # Load (or compile) the compiled update now, before the run, on a copy of the
        # state: its first call costs about 0.25 s with numba's cache on disk (seconds
        # without), which at a run's first frame stalled the host past a sample, near the
        # device watchdog's 300 ms (a clean pty run came out degraded under load).
        if self._two:
            self._fn(self._st.copy(), self._kk, 0.05, 0.0, math.nan, 0.0, math.nan, 0.0, 0.0)
        else:
            self._fn_any(self._st.copy(), self._kk, np.zeros(2 * n), 0.05, 1, 0.05)

    @property
    def temps_c(self) -> list[float]:
        """Current estimate per wire, °C (nan for a disabled wire)."""
        out: list[float] = self._st[:, 0].tolist()
        return out

    @property
    def fractions(self) -> list[float]:
        """The estimate's austenite fraction per wire (0 where the latent heat is not counted)."""
        out: list[float] = self._st[:, 1].tolist()
        return out

    @property
    def peaks_c(self) -> list[float]:
        """Highest estimate per wire so far, °C (nan for a disabled wire)."""
        out: list[float] = self._st[:, 2].tolist()
        return out

    @staticmethod
    def _wire_consts(lim: HeatLimits) -> tuple[float | bool, ...]:
        """The constants :func:`smarig.control.heat_kernel.wire_update` takes after its state,
        in its order."""
        (c, h0, hs, hmin, area, amb, r_hot, supply, r_sh, r_ds, r_ser, pulse_f, r_lead,
         bound) = lim._k  # fmt: skip
        lat = float(lim.latent_j)
        h_lo, h_hi, c_lo, c_hi = lim._windows if lat > 0.0 else (0.0, 0.0, 0.0, 0.0)
        return (float(c), float(h0), float(hs), float(hmin), float(area), float(amb),
                float(r_hot), float(supply), float(r_sh), float(r_ds), float(r_ser),
                float(pulse_f), float(r_lead), bool(bound), lat, float(h_lo), float(h_hi),
                float(c_lo), float(c_hi), float(lim.max_temp_c))  # fmt: skip

    def summary(self) -> dict[str, dict[str, float | bool]]:
        """Per wire, what the run's summary.json records of its budget."""
        out: dict[str, dict[str, float | bool]] = {}
        for k, lim in enumerate(self.limits):
            if lim is None:
                out[self.names[k]] = {"disabled": True}
            else:
                out[self.names[k]] = {"disabled": False, "max_temp_c": lim.max_temp_c,
                                      "peak_estimate_c": round(self.peaks_c[k], 1),
                                      "max_full_power_s": lim.max_full_s}
        return out

    def update(self, t_s: float, duties: Sequence[float], r_ohm: Sequence[float]) -> str | None:
        """Advance the estimates to device time ``t_s``.

        ``duties`` is what heated each wire since the previous update, 0..255
        (the runner passes the larger of the duty it commanded after the
        previous frame and the duty this frame echoes).

        Returns
        -------
        str or None
            A trip reason (the first wire at its limit), or None.
        """
        prev, self._t = self._t, t_s
        if prev is None or not t_s > prev:
            return None
        dt = t_s - prev
        # HeatLimits.power_w, advance_c / advance_latent and the look-ahead of every wire,
        # compiled (smarig.control.heat_kernel: the same operations in the same order)
        if self._two and len(r_ohm) >= 2:  # the common rig, its inputs as arguments
            fn = self._fn
            k = fn(self._st, self._kk, dt, float(duties[0]), r_ohm[0], float(duties[1]),
                   r_ohm[1], 0.0, 0.0)
            if fn is self._kernel.supervise3:  # compiled now: call it past its dispatcher
                self._fn = self._kernel.entry_point(fn)
        else:
            n_sub = max(1, math.ceil(dt / _SUBSTEP_S))
            h = dt / n_sub
            x = self._x
            n_r = len(r_ohm)
            for k in self._on:
                x[2 * k] = float(duties[k])
                x[2 * k + 1] = r_ohm[k] if k < n_r else math.nan
            fn = self._fn_any
            k = fn(self._st, self._kk, x, dt, n_sub, h)
            if fn is self._kernel.supervise:
                self._fn_any = self._kernel.entry_point(fn)
        trip = None
        if k >= 0:
            lim = self.limits[k]
            assert lim is not None
            trip = (
                f"interlock heat_budget: {self.names[k]} estimated at {float(self._st[k, 0]):.0f} °C, "
                f"reaching its limit of {lim.max_temp_c:g} °C (budget: {lim.max_full_s:.1f} s at "
                f"full power from the idle wire, constant duty up to {lim.max_steady_duty}): "
                "heaters off; the recipe heats this wire longer or harder than it can take "
                "(rig.heat_budget, docs/operating.md section 9)"
            )
        return trip
