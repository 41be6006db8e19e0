"""Model-based displacement tracking: inverse-model feedforward, state observer, PI.

One wire is driven (the others stay off). Each sample, in this order
(docs/tracking.md has the equations):

1. **Propagate.** The wire model (a :class:`~smarig.plant.WireParams`, from a preset
   or a ``smarig fit`` file, never from the simulator) is stepped over the last
   interval with the duty the device says it applied, plus the measurement
   pulse's full-power on-time (``d_eff = d + (1 - d) pulse_s / dt``).
2. **Correct** (the observer). The displacement innovation ``e_D = D_meas -
   D_model`` is turned into a fraction innovation ``e_xi = e_D / G`` (G the
   model's displacement per unit fraction). On a branch where the fraction moves
   with temperature (heating curve, cooling curve below MS_i) the model's
   temperature is moved by ``L_D e_xi / (dxi/dT)`` (at most ``max_step_k``) and its
   fraction put back on that branch at the new temperature; on a flat branch
   (maintaining stage, fully martensite or austenite) the fraction itself is
   moved by ``L_D e_xi``. The resistance innovation moves the temperature by
   ``L_R e_R / (dR/dT)``. Both are constant-gain corrections (a scalar
   steady-state Kalman gain per measurement), chosen on sim://. Optionally
   (``ambient_tau_s`` > 0, off by default) the model's ambient is a slow bias state,
   moved by the temperature corrections the observer keeps having to make
   (:meth:`WireModel.adapt_ambient`).
3. **Feedforward.** The duty that, held for ``horizon_s`` from a copy of the
   corrected state, brings the model's displacement to the target
   (:func:`smarig.plant.inverse.duty_for`), bounded to what the wire can do: 0
   (free convection is the only cooling) to full supply. The target
   (``preview``): ``ramps`` (default) the reference now plus its change along
   its ramps over the horizon, steps left out (a programmed ramp, sine or
   triangle is followed ahead, a step is not heated for before it comes);
   ``future`` ``ref(t + horizon_s)``; ``slope`` ``ref(t) + horizon_s slope(t)``
   (nothing of the future known, only the slope now).
   Feedforward target and PI reference are limited to 98 % of the model's
   stroke: a reference beyond it is not chased with full heat.
   **Switching preview.** Ahead of a fall (rise) of the reference that the model's
   free-cooling (full-heating) curve from the corrected state cannot follow, the heat
   is cut (set to full) before the reference moves, by the time that minimises the
   squared error of a step (:meth:`TrackingController.switching`); the PI holds.
4. **Feedback.** A PI on ``ref(t) - D_meas`` is added to it (counts), its
   integral frozen while the sum is saturated in the error's direction
   (anti-windup) and started from zero output at the reference's start
   (bumpless).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smarig.control.base import Output, Sample
from smarig.control.pi import PIGains, PILoop
from smarig.control.references import Reference
from smarig.plant import kernel
from smarig.plant.inverse import disp_m, duty_for, trajectory
from smarig.plant.params import RigParams, WireParams
from smarig.types import PWM_MAX


@dataclass(frozen=True)
class ObserverGains:
    """Observer gains (docs/tracking.md).

    Attributes
    ----------
    disp : float, 0..1
        Fraction of the displacement innovation removed per sample.
    resistance : float, 0..1
        Fraction of the resistance-implied temperature error removed per sample.
    max_step_k : float, K
        Largest temperature correction in one sample.
    ambient_tau_s : float, s
        Time constant of the ambient (heat-loss) bias estimate (0: not estimated).
    ambient_max_k : float, K
        Largest ambient bias estimated, either way from the recipe's ambient.
    """

    disp: float = 0.3
    resistance: float = 0.01
    max_step_k: float = 2.0
    ambient_tau_s: float = 0.0
    ambient_max_k: float = 10.0


@dataclass(frozen=True)
class TrackingSettings:
    """What :class:`TrackingController` needs (built from a recipe by the runner).

    Attributes
    ----------
    reference : Reference
    model : WireParams
        Model of the driven wire, its ``ambient_c`` the rig's as the operator gave it.
    circuit : RigParams
        Supply, shunt, spring and pretension the model sits in.
    wire : int
        Channel of the driven wire.
    n_wires : int
    idle_compliance_m_n : float, m/N
        Sum of the other wires' compliance (they are in series with the driven one).
    pulse_s : float, s
        Measurement pulse's full-power on-time per sample (0: pulse off).
    settle_s : float, s
        Time the model idles at the pulse duty before the run (the device samples
        with its pulses before the host starts).
    period_s : float, s
        Nominal sample period (for the settle).
    horizon_s : float, s
        Feedforward horizon.
    gains : PIGains
        Feedback PI, counts per mm and counts per (mm s).
    observer : ObserverGains
    cool_s : float, s
        Run time after the reference ends, heater off.
    """

    reference: Reference
    model: WireParams
    circuit: RigParams
    wire: int = 0
    n_wires: int = 1
    idle_compliance_m_n: float = 0.0
    pulse_s: float = 0.0
    settle_s: float = 90.0
    period_s: float = 0.05
    horizon_s: float = 1.0
    gains: PIGains = PIGains(200.0, 40.0)
    observer: ObserverGains = ObserverGains()
    cool_s: float = 60.0
    iters: int = 10
    preview: str = "ramps"
    lookahead_s: float = 10.0
    switch_tol_mm: float = 0.02

    def target_mm(self, t: float) -> float:
        """Feedforward target, mm, for the sample at ``t`` (module docstring, point 3)."""
        ref = self.reference
        if self.preview == "future":
            return ref(t + self.horizon_s)
        if self.preview == "slope":
            return ref(t) + self.horizon_s * ref.slope(t)
        return ref(t) + ref.ramp_change(t, t + self.horizon_s)


#: Share of the model's stroke a reference is limited to (feedforward target and PI).
STROKE_USE = 0.98

#: Extra frames.csv columns written by this controller (after the standard ones).
EXTRA_COLUMNS = ("model_t_c", "model_xi", "model_disp_mm", "ff_duty", "switch",
                 "model_ambient_c")

#: The ambient bias state is moved only while the model's displacement is within this
#: of the measured one before the correction (mm): a larger innovation is a state error
#: (the fraction or the branch being off), not a heat-balance bias, and integrating the
#: corrections it causes can run the estimate to its bound.
AMBIENT_GATE_MM = 0.01

#: Time step of the switching preview's model curves, s.
LOOKAHEAD_STEP_S = 0.05


class WireModel:
    """The observer's copy of one wire: kernel state arrays plus the series mechanics."""

    def __init__(self, wire: WireParams, circuit: RigParams, idle_compliance_m_n: float) -> None:
        self.P, self.S, self.E, self.OUT = kernel.build([wire], circuit)
        self.p, self.s, self.e, self.out = self.P[0], self.S[0], self.E[0], self.OUT[0]
        self.nn = int(wire.n_nodes)
        c0 = wire.length_m / (wire.area_m2 * wire.youngs_m_pa)
        cd = wire.length_m / wire.area_m2 * (1.0 / wire.youngs_a_pa - 1.0 / wire.youngs_m_pa)
        k = circuit.spring_n_per_m
        self.mech = np.array([c0, cd, k, circuit.pretension_n, idle_compliance_m_n])
        # displacement per unit fraction, m (the stroke through the spring)
        self.gain_m = wire.stroke_m / (1.0 + k * (c0 + idle_compliance_m_n + 0.5 * cd))
        self.s2, self.e2, self.out2 = self.s.copy(), self.e.copy(), self.out.copy()
        self.heating = False
        #: the ambient the operator gave (the model's, before any bias is estimated), degC
        self.ambient0_c = float(self.p[kernel.P_AMB])
        #: temperature correction of the last :meth:`correct`, mean over the nodes, K
        self.last_dt_k = 0.0

    @property
    def ambient_bias_k(self) -> float:
        """Estimated ambient (heat-loss) bias: the model's ambient minus the recipe's, K."""
        return float(self.p[kernel.P_AMB]) - self.ambient0_c

    def adapt_ambient(self, dt: float, g: ObserverGains, e_d_mm: float = 0.0) -> None:
        """Move the model's ambient by the observer's last temperature correction.

        A model ambient off by ``b`` K makes the model's temperature drift by
        ``dT/dt = -g_a b`` with ``g_a = A (h0 + 2 hs (T - T_amb)) / C`` (the sensitivity of
        the convective loss ``h(T) A (T - T_amb)``, ``h = h0 + hs (T - T_amb)``, per node
        heat capacity C) and the observer takes that drift out again every sample. So
        ``dT_corr / (g_a dt)`` measures the bias; it is integrated with time constant
        ``ambient_tau_s`` (a random-walk bias state of the observer, its steady-state gain
        ``dt / tau``), within ``ambient_max_k`` of the recipe's ambient, and only while
        the displacement innovation ``e_d_mm`` is within ``AMBIENT_GATE_MM`` (a gated
        update: a larger innovation is a state error, not a bias).
        """
        if g.ambient_tau_s <= 0 or dt <= 0 or not abs(e_d_mm) <= AMBIENT_GATE_MM:
            return
        p = self.p
        t = self.t_c
        amb = float(p[kernel.P_AMB])
        h = max(float(p[kernel.P_HMIN]), float(p[kernel.P_H0]) + float(p[kernel.P_HS]) * (t - amb))
        ga = float(p[kernel.P_AREA]) * (h + float(p[kernel.P_HS]) * (t - amb)) / float(p[kernel.P_CAP])
        if ga <= 0:
            return
        step = min(1.0, dt / g.ambient_tau_s) * self.last_dt_k / (ga * dt)
        lo, hi = self.ambient0_c - g.ambient_max_k, self.ambient0_c + g.ambient_max_k
        p[kernel.P_AMB] = min(hi, max(lo, amb + step))

    def advance(self, dt: float, duty: float) -> None:
        t0 = float(self.out[kernel.O_T])
        kernel.advance_wire(self.P, self.S, self.E, self.OUT, 0, dt, min(1.0, max(0.0, duty)))
        t1 = float(self.out[kernel.O_T])
        if t1 != t0:
            self.heating = t1 > t0

    def disp_m(self) -> float:
        return float(disp_m(self.out, self.mech))

    @property
    def t_c(self) -> float:
        return float(self.out[kernel.O_T])

    @property
    def xi(self) -> float:
        return float(self.out[kernel.O_XI])

    def r_ohm(self) -> float:
        return float(self.out[kernel.O_R])

    def _refresh(self) -> None:
        kernel._outputs(self.P, self.S, self.E, self.OUT, 0)

    def _cool_curve(self, sk: np.ndarray, t: float) -> float:
        p = self.p
        return float(sk[kernel.S_XITOP]) * kernel._cosf(
            (t - p[kernel.P_MF]) / (sk[kernel.S_MSEFF] - p[kernel.P_MF]))

    def correct(self, e_xi: float, e_r_ohm: float, g: ObserverGains) -> None:
        """Move the state by the innovations (fraction ``e_xi``, resistance ``e_r_ohm``)."""
        p = self.p
        lim = g.max_step_k
        dt_sum = 0.0
        for k in range(self.nn):
            sk = self.s[k]
            t = float(sk[kernel.S_T])
            xi = float(sk[kernel.S_XI])
            xh = kernel._xi_heating(self.P, 0, t)
            dT = 0.0
            on_heat = self.heating and abs(xi - xh) < 1e-9 and 0.0 < xi < 1.0
            on_cool = (not self.heating and sk[kernel.S_STAGE] == kernel.DECREASE
                       and abs(xi - self._cool_curve(sk, t)) < 1e-9 and 0.0 < xi < 1.0)
            if on_heat or on_cool:
                h = 0.05
                if on_heat:
                    sens = (kernel._xi_heating(self.P, 0, t + h) - kernel._xi_heating(self.P, 0, t - h)) / (2 * h)
                else:
                    sens = (self._cool_curve(sk, t + h) - self._cool_curve(sk, t - h)) / (2 * h)
                if sens > 1e-4:
                    dT = g.disp * e_xi / sens
            # resistance: R = xi R_A(T) + (1 - xi) R_M(T)
            drdt = xi * p[kernel.P_SA] + (1.0 - xi) * p[kernel.P_SM]
            if math.isfinite(e_r_ohm) and drdt > 1e-6:
                dT += g.resistance * e_r_ohm / drdt
            dT = max(-lim, min(lim, dT))
            dt_sum += dT
            if dT != 0.0:
                t_new = t + dT
                sk[kernel.S_T] = t_new
                if on_heat:
                    sk[kernel.S_XI] = kernel._xi_heating(self.P, 0, t_new)
                elif on_cool:
                    sk[kernel.S_XI] = max(kernel._xi_heating(self.P, 0, t_new), self._cool_curve(sk, t_new))
            if not (on_heat or on_cool) and e_xi != 0.0:
                x = min(1.0, max(0.0, xi + g.disp * e_xi))
                sk[kernel.S_XI] = x
                if sk[kernel.S_STAGE] != kernel.DECREASE or x > sk[kernel.S_XITOP]:
                    sk[kernel.S_XITOP] = max(x, 1e-6)
                if sk[kernel.S_XIR] > x:
                    sk[kernel.S_XIR] = x
        self.last_dt_k = dt_sum / self.nn
        self._refresh()

    def duty_for(self, horizon_s: float, target_m: float, lo: float, hi: float,
                 iters: int) -> float:
        return float(duty_for(self.p, self.s, self.e, self.out, horizon_s, target_m, lo, hi,
                              iters, self.mech, self.s2, self.e2, self.out2))

    def trajectory(self, step_s: float, duty: float, y: np.ndarray) -> np.ndarray:
        """Displacements (m) at ``step_s, 2 step_s, ...`` at a constant duty (into ``y``)."""
        trajectory(self.p, self.s, self.e, self.out, step_s, duty, self.mech, self.s2, self.e2,
                   self.out2, y)
        return y


class TrackingController:
    """Inverse-model feedforward + observer + PI on one wire (module docstring)."""

    extra_columns = EXTRA_COLUMNS

    def __init__(self, settings: TrackingSettings) -> None:
        st = settings
        self.st = st
        self.reference = st.reference
        self.n_wires = st.n_wires
        self.model = WireModel(st.model, st.circuit, st.idle_compliance_m_n)
        pulse_frac = min(1.0, st.pulse_s / st.period_s) if st.period_s > 0 else 0.0
        if st.settle_s > 0 and pulse_frac > 0:
            n = int(round(st.settle_s / st.period_s))
            for _ in range(n):
                self.model.advance(st.period_s, pulse_frac)
        # a reference beyond the model's stroke is tracked to 98 % of that stroke, not
        # chased with full heat (the feasibility check warns about it)
        self.max_mm = STROKE_USE * model_stroke_mm(st)
        self.loop = PILoop(st.gains, direction=1, out_min=-PWM_MAX, out_max=PWM_MAX)
        self._t_last = math.nan
        self._d0_m = math.nan
        self._started = False
        self.ff_counts = 0.0
        n_look = int(round(st.lookahead_s / LOOKAHEAD_STEP_S))
        self._look_s = LOOKAHEAD_STEP_S * np.arange(1, n_look + 1)
        self._look_y = np.empty(n_look)
        # the reference sampled once on the lookahead's grid (read ahead from it)
        self._ref_t = np.arange(0.0, st.reference.end_s + st.lookahead_s + LOOKAHEAD_STEP_S,
                                LOOKAHEAD_STEP_S)
        self._ref_v = np.array([st.reference(x) for x in self._ref_t])
        # direction of the reference's last change at each grid time (+1 before any change)
        d = np.sign(np.diff(self._ref_v, prepend=self._ref_v[0]))
        last = 1.0
        for k, v in enumerate(d):
            last = v if v != 0 else last
            d[k] = last
        self._ref_dir = d
        #: switching preview in force: -1 heater off ahead of a fall, +1 full heat ahead of
        #: a rise, 0 none (the inverse and the PI)
        self.switch = 0
        #: feasibility warnings (recorded as ``infeasible`` events at the first frame)
        self.warnings: list[str] = []

    def _pulse(self, dt: float) -> float:
        return min(1.0, self.st.pulse_s / dt) if dt > 0 and self.st.pulse_s > 0 else 0.0

    def switching(self, t: float, y_mm: float) -> int:
        """Switching preview (docs/tracking.md): -1 to cut the heat now ahead of a fall
        of the reference, +1 to heat at full now ahead of a rise, -2 / +2 ahead of a
        step in the direction of the leg that reached the level held (the wire is moved
        to the edge of the tolerance band only), 0 otherwise.

        For a step of the reference from ``a`` to ``b`` at time T, and a wire that leaves
        ``a`` along its fastest curve y(s) (free cooling for a fall, full heating for a
        rise) when the switch is made at T - tau, the squared error
        J(tau) = int_0^tau (y - a)^2 + int_tau^.. (y - b)^2 is least where
        dJ/dtau = (y(tau) - a)^2 - (y(tau) - b)^2 = 0: y(tau) = (a + b) / 2, the wire
        halfway when the reference steps. So each future reference value r(t + s) of
        the lookahead (up to the reference's end) that differs from the reference now
        by more than ``switch_tol_mm`` is taken as such a step, and the switch is made
        now if the model's fastest curve from its present state, y(s), does not reach
        halfway from ``y_mm`` to r(t + s) by then. A fall ahead is checked first (its
        nearest hit wins); a rise only before that.
        """
        st = self.st
        n = len(self._look_s)
        if n == 0:
            return 0
        ref = self.reference
        r_now = min(ref(t), self.max_mm)
        # up to the reference's end only: after it the heater is off (the run's cooling
        # phase), there is nothing to track ahead of
        n = int(np.searchsorted(self._look_s, ref.end_s - t - 1e-6, side="left"))
        if n == 0:
            return 0
        # the grid value at or before each t + s (never a step early: interpolating
        # would smear a step over the grid interval before it)
        idx = np.minimum(((t + self._look_s[:n]) / LOOKAHEAD_STEP_S).astype(np.int64),
                         len(self._ref_v) - 1)
        fut = np.minimum(self._ref_v[idx], self.max_mm)
        tol = st.switch_tol_mm
        # On a hold, a step ahead in the direction of the leg that reached the level would
        # be anticipated by carrying the wire past the level it holds before the reference
        # moves (an overshoot of that level): such a step gets +-2, the wire moved to the
        # edge of the tolerance band only (``switch_tol_mm`` past the level, the inverse
        # and the PI on that), so a wire that sits on a flat branch of its loop is brought
        # to the branch the step needs without leaving the band. A reversal gets +-1 (full
        # heat / heater off). On a ramp both directions get +-1 (the leg's level is its end).
        i = min(len(self._ref_dir) - 1, max(0, int(t / LOOKAHEAD_STEP_S)))
        # (before the reference starts the wire rests at 0: its first rise is a reversal)
        same = int(self._ref_dir[i]) if (ref.slope(t) == 0.0 and t >= ref.start_s) else 0
        rises = fut > r_now + tol
        falls = fut < r_now - tol
        m = self.model
        first = n
        out = 0
        if falls.any():
            y = (m.trajectory(LOOKAHEAD_STEP_S, self._pulse(st.period_s), self._look_y)[:n]
                 - self._d0_m) * 1e3
            hit = np.nonzero(falls & (y > 0.5 * (y_mm + fut)))[0]
            if len(hit):
                first, out = int(hit[0]), (-2 if same < 0 else -1)
        if rises[:first].any():
            y = (m.trajectory(LOOKAHEAD_STEP_S, 1.0, self._look_y)[:n] - self._d0_m) * 1e3
            if np.any(rises[:first] & (y[:first] < 0.5 * (y_mm + fut[:first]))):
                out = 2 if same > 0 else 1
        return out
        return out

    def update(self, sample: Sample) -> Output:
        st = self.st
        w = st.wire
        m = self.model
        t = sample.t_s
        first = not math.isfinite(self._t_last)
        dt = st.period_s if first else max(t - self._t_last, 1e-6)
        if not first:
            d = sample.duties[w] / PWM_MAX
            pf = self._pulse(dt)
            m.advance(dt, d + (1.0 - d) * pf)
        self._t_last = t
        if first:
            self._d0_m = m.disp_m()
        # observer
        d_model_mm = (m.disp_m() - self._d0_m) * 1e3
        e_xi = 0.0
        if math.isfinite(sample.disp_mm) and m.gain_m > 0:
            e_xi = (sample.disp_mm - d_model_mm) / (m.gain_m * 1e3)
        r = sample.r_raw_ohm[w] if w < len(sample.r_raw_ohm) else math.nan
        e_r = r - m.r_ohm() if math.isfinite(r) else math.nan
        m.correct(e_xi, e_r, st.observer)
        if not first:
            m.adapt_ambient(dt, st.observer, sample.disp_mm - d_model_mm)
        d_model_mm = (m.disp_m() - self._d0_m) * 1e3

        ref = self.reference(t)
        ref_c = min(ref, self.max_mm)
        active = self.reference.start_s <= t < self.reference.end_s
        u = 0.0
        ff = 0.0
        self.switch = 0
        if t < self.reference.start_s:
            # before the reference starts the same preview may heat at full ahead of its
            # first rise (the wire then arrives half way when the reference does); nothing
            # else runs before the start, and the PI starts bumpless with the reference
            if self.switching(t, d_model_mm) == 1:
                self.switch = 1
                ff = u = float(PWM_MAX)
        elif active:
            self.switch = self.switching(t, d_model_mm)
            if abs(self.switch) == 1:
                # heater off / full ahead of the reference's change; the PI holds its
                # integral (it would fight the preview: the wire leaves the level early)
                ff = 0.0 if self.switch < 0 else float(PWM_MAX)
                u = ff
            else:
                pf = self._pulse(st.period_s)
                target_mm = min(st.target_mm(t), self.max_mm)
                if self.switch:
                    # to the edge of the band ahead of a same-direction step (switching)
                    ref_c = min(self.max_mm, ref_c + 0.5 * self.switch * st.switch_tol_mm)
                    target_mm = ref_c
                target_m = target_mm * 1e-3 + self._d0_m
                d_eff = m.duty_for(st.horizon_s, target_m, pf, 1.0, st.iters)
                ff = PWM_MAX * (d_eff - pf) / (1.0 - pf) if pf < 1.0 else 0.0
                ff = min(float(PWM_MAX), max(0.0, ff))
                self.loop.out_min, self.loop.out_max = -ff, PWM_MAX - ff
                if not self._started:
                    self.loop.start(ref_c, sample.disp_mm, 0.0)  # bumpless: the PI starts at 0
                    self._started = True
                fb = (self.loop.update(ref_c, sample.disp_mm, dt)
                      if math.isfinite(sample.disp_mm) else 0.0)
                u = min(float(PWM_MAX), max(0.0, ff + fb))
        self.ff_counts = ff
        duty = int(round(u))
        duties = tuple(duty if k == w else 0 for k in range(self.n_wires))
        states = tuple(("tracking" if duty else "cooling") if k == w else "off"
                       for k in range(self.n_wires))
        done = t >= self.reference.end_s + st.cool_s
        return Output(duties, states, "tracking" if t <= self.reference.end_s else "cooling",
                      (None,) * self.n_wires, ref, done, extra=(round(m.t_c, 3), round(m.xi, 5), round(d_model_mm, 5),
                                   round(ff, 2), self.switch,
                                   round(float(m.p[kernel.P_AMB]), 3)))

    def events(self) -> list[dict]:
        if not math.isfinite(self._t_last):
            return []
        return [{"t_s": 0.0, "wire": self.st.wire, "kind": "infeasible", "detail": w}
                for w in self.warnings]


@dataclass(frozen=True)
class Infeasible:
    """A stretch of the reference the model cannot follow within the tolerance.

    Attributes
    ----------
    kind : str
        ``beyond_stroke`` (the reference leaves the model's range),
        ``cooling`` (it falls faster than free cooling allows, heater off),
        ``heating`` (it rises faster than full heating allows).
    start_s, end_s : float, s
    max_err_mm : float, mm
        Largest |reference - model| in the stretch.
    """

    kind: str
    start_s: float
    end_s: float
    max_err_mm: float

    def message(self) -> str:
        what = {
            "beyond_stroke": "the reference is beyond the model's stroke",
            "cooling": "the reference falls faster than free cooling allows (heater off)",
            "heating": "the reference rises faster than full heating allows",
        }[self.kind]
        return (f"reference infeasible {self.start_s:.1f}-{self.end_s:.1f} s: {what}; the model "
                f"lags it by up to {self.max_err_mm:.3f} mm there (an error physics causes, "
                "not the controller)")


def model_stroke_mm(settings: TrackingSettings) -> float:
    """Largest displacement the model gives (fully austenite just above Af), mm from rest."""
    m = WireModel(settings.model, settings.circuit, settings.idle_compliance_m_n)
    d0 = m.disp_m()
    for k in range(m.nn):
        m.s[k, kernel.S_T] = settings.model.af_c
        m.s[k, kernel.S_XI] = 1.0
    m._refresh()
    return (m.disp_m() - d0) * 1e3


def feasibility(settings: TrackingSettings, tol_mm: float = 0.02) -> list[Infeasible]:
    """Run the feedforward alone on the model along the reference (a perfect plant) and
    report where it cannot follow within ``tol_mm``, and why."""
    st = settings
    ref = st.reference
    stroke = model_stroke_mm(st)
    ctl = TrackingController(st)
    m = ctl.model
    t = 0.0
    dt = st.period_s
    pf = ctl._pulse(dt)
    kinds: list[tuple[float, str, float]] = []
    d0 = m.disp_m()
    n = int(math.ceil((ref.end_s) / dt)) + 1
    for i in range(n):
        t = i * dt
        y = (m.disp_m() - d0) * 1e3
        r = ref(t)
        kind = ""
        err = r - y
        if ref.start_s <= t < ref.end_s:
            if r > stroke + tol_mm:
                kind = "beyond_stroke"
            elif abs(err) > tol_mm:
                kind = "heating" if err > 0 else "cooling"
        kinds.append((t, kind, abs(err)))
        duty = pf
        if ref.start_s <= t < ref.end_s:
            target = st.target_mm(t) * 1e-3 + d0
            duty = m.duty_for(st.horizon_s, target, pf, 1.0, st.iters)
        m.advance(dt, duty)
    out: list[Infeasible] = []
    cur: list | None = None
    for t, kind, err in kinds:
        if cur is not None and kind == cur[0]:
            cur[2] = t
            cur[3] = max(cur[3], err)
            continue
        if cur is not None and cur[0]:
            out.append(Infeasible(cur[0], cur[1], cur[2], cur[3]))
        cur = [kind, t, t, err]
    if cur is not None and cur[0]:
        out.append(Infeasible(cur[0], cur[1], cur[2], cur[3]))
    return out
