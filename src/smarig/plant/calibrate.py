"""Re-derive the ``sma1``, ``sma2`` and ``ch6`` presets from the thesis's figures.

``smarig calibrate-presets`` (docs/simulator.md, "Calibration"). Steps:

1. Read ``data/thesis_figures.yaml`` (each figure with its source and whether
   it is fitted, ``calibration``, or only compared, ``check``).
2. Fit the thermal and kinetic constants of both wires at once
   (:func:`fit`): shared material and air constants (free convection h0 and
   its slope, the thermal expansion of both phases, the bare wire's
   resistance, the ends' conductance to the frame) and per-wire
   transformation temperatures, eq. 6-14's e, stroke and end heat capacity,
   by bounded least squares (scipy) on the calibration figures, each scaled by
   its tolerance. Runs are the noise-free kernel runs of
   :mod:`smarig.plant.fastsim`.
   The fitted wires are written as ``sma1_nodes`` and ``sma2_nodes``.
3. Solve each wire's resistance lines through the chapter 4 corners
   (:func:`smarig.plant.calibration.solve_resistance_lines`, iterated).
4. Write the preset files (``data/presets/*.yaml``) and the table of
   docs/simulator.md: every figure, in-sample for calibration rows with the
   leave-one-out prediction beside it (the fit repeated without that row,
   warm-started), and check rows.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from smarig.errors import PlantError
from smarig.plant.params import RIG_PRESETS, RigParams, WireParams, wire_to_dict

DATA = Path(__file__).resolve().parent / "data"
FIGURES = DATA / "thesis_figures.yaml"
PRESET_DIR = DATA / "presets"
WIRES = ("sma1", "sma2")


@dataclass(frozen=True)
class Figure:
    id: str
    source: str
    wire: str
    heat_s: float
    volts: float
    quantity: str
    value: float
    tol: float  # absolute
    tol_text: str
    use: str
    at_s: float = 0.0
    #: "min": the thesis's value is a lower bound (the wire did at least this); the row
    #: counts only while the simulated value is below it
    bound: str = ""


def load_figures(path: Path = FIGURES) -> tuple[list[Figure], dict[str, Any]]:
    """The figures and the raw document (corners, ch6 table) of the data file."""
    import yaml

    doc = yaml.safe_load(path.read_text())
    out = []
    for f in doc["figures"]:
        tol = f["tol"]
        if isinstance(tol, dict):
            t_abs, text = abs(f["value"]) * tol["rel"], f"{100 * tol['rel']:g} %"
        else:
            t_abs, text = float(tol), f"{tol:g}"
        if f["use"] not in ("calibration", "check"):
            raise PlantError(f"{path}: {f['id']}: use: expected calibration or check")
        if f.get("bound", "") not in ("", "min"):
            raise PlantError(f"{path}: {f['id']}: bound: expected min (or no bound)")
        out.append(
            Figure(
                f["id"],
                f["source"],
                f["wire"],
                float(f.get("run", {}).get("heat_s", 0.0)),
                float(f.get("run", {}).get("volts", 5.0)),
                f["quantity"],
                float(f["value"]),
                t_abs,
                text,
                f["use"],
                float(f.get("at_s", 0.0)),
                str(f.get("bound", "")),
            )
        )
    return out, doc


# ----------------------------------------------------------------- the parameter vector

#: Constants fixed by physics or by the rig, not fitted (docs/simulator.md).
FIXED: dict[str, Any] = {
    # 12 nodes, 3.4 mm at the clamps growing 1.5x a node to 25.6 mm in the middle: the
    # clamps' cooled ends resolved as by 48 equal nodes, at the cost of 12 (docs/simulator.md,
    # "Graded nodes"; benchmarks/node_mesh.py)
    "n_nodes": 12,
    "node_grading": 1.5,
    "conductivity_w_mk": 15.0,  # NiTi: about 8.6 (martensite) to 18 (austenite) W/(m K)
    "end_contact_w_k": 0.2,
    # crimp and clamp contacts: about 25 mOhm at each end of the roughly 0.5 ohm of leads
    # and contacts inside the taps; the rest is copper leads away from the wire
    "lead_heat_fraction": 0.1,
    "lead_tcr_per_k": 3.9e-3,
    "latent_heat_j_kg": 24.2e3,
    # a crimp in a screw clamp on the rig's frame: contact and clamp body to the frame,
    # 0.02 W/K; fitted freely the value went to its lower bound (0.002 W/K), a clamp that
    # floats thermally and stores heat from cycle to cycle (end time constant 25 min)
    "end_frame_w_k": 0.02,
}

#: (name, lower, upper, start) of the shared constants.
SHARED = [
    ("h0_w_m2k", 30.0, 80.0, 55.0),
    ("h_slope_w_m2k2", 0.0, 0.6, 0.05),
    ("alpha_a_per_k", 5e-6, 15e-6, 12e-6),
    ("alpha_m_per_k", 4e-6, 14e-6, 8e-6),
    # the bare 0.5 mm x 140 mm wire: about 4.3 ohm/m in actuator-wire datasheets (0.60 ohm);
    # the fit is allowed up to twice that (contacts inside the crimps heat the wire ends)
    ("r_bare_ohm", 0.55, 1.2, 0.95),
    # half-width of the transformation temperatures' spread along the wire (composition
    # and heat-treatment variation; a DSC peak of a commercial wire spans 10-30 K)
    ("ttr_spread_k", 0.0, 15.0, 8.0),
]
#: (name, lower, upper, start) per wire: As, Af - As, As - Ms, Ms - Mf, e - Ms, stroke, end C.
PER_WIRE = [
    ("as_c", 40.0, 85.0, 58.0),
    ("d_af", 5.0, 50.0, 14.0),
    ("d_ms", 0.0, 25.0, 7.0),
    ("d_mf", 3.0, 30.0, 10.0),
    ("d_e", 0.0, 30.0, 20.0),
    ("stroke_mm", 0.6, 1.2, 0.9),
    # crimp, the wire inside it and the part of the clamp that follows it: 0.05-1 J/K
    ("end_heat_capacity_j_k", 0.05, 1.0, 0.3),
]
#: Start values that differ from PER_WIRE's for one wire.
START = {"sma2": {"as_c": 60.0, "d_af": 10.0, "stroke_mm": 0.75, "d_e": 10.0}}


def _names() -> list[str]:
    return [n for n, *_ in SHARED] + [f"{w}.{n}" for w in WIRES for n, *_ in PER_WIRE]


def bounds() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lo = [b[1] for b in SHARED] + [b[1] for _ in WIRES for b in PER_WIRE]
    hi = [b[2] for b in SHARED] + [b[2] for _ in WIRES for b in PER_WIRE]
    x0 = [b[3] for b in SHARED] + [
        START.get(w, {}).get(b[0], b[3]) for w in WIRES for b in PER_WIRE
    ]
    return np.array(lo), np.array(hi), np.array(x0)


def wires_from_x(
    x: np.ndarray, base: dict[str, WireParams], corners: dict[str, dict[str, float]]
) -> dict[str, WireParams]:
    """WireParams of both wires for parameter vector ``x`` (resistance lines from ``base``)."""
    xs = [float(v) for v in x]
    sh = dict(zip([n for n, *_ in SHARED], xs[: len(SHARED)], strict=True))
    out = {}
    npw = len(PER_WIRE)
    freed: dict[str, Any] = {n: sh[n] for n in _FREEABLE if n in sh}  # a variant's --bound
    for k, w in enumerate(WIRES):
        v = dict(
            zip(
                [n for n, *_ in PER_WIRE],
                xs[len(SHARED) + k * npw : len(SHARED) + (k + 1) * npw],
                strict=True,
            )
        )
        as_c = v["as_c"]
        ms = as_c - v["d_ms"]
        e = ms + v["d_e"]
        b = base[w]
        # the bare wire's martensite resistance is shared; the rest of the measured
        # cold tap-to-tap resistance (R_mf) is leads and contacts
        r_lead = corners[w]["R_mf"] - sh["r_bare_ohm"]
        out[w] = replace(
            b,
            **FIXED,
            h0_w_m2k=sh["h0_w_m2k"],
            h_slope_w_m2k2=sh["h_slope_w_m2k2"],
            alpha_a_per_k=sh["alpha_a_per_k"],
            alpha_m_per_k=sh["alpha_m_per_k"],
            ttr_spread_k=sh["ttr_spread_k"],
            as_c=as_c,
            af_c=as_c + v["d_af"],
            ms_c=ms,
            mf_c=ms - v["d_mf"],
            e_c=e,
            q_c=ms - e,
            stroke_m=_free_stroke(v["stroke_mm"], b),
            end_heat_capacity_j_k=v["end_heat_capacity_j_k"],
            r_lead_ohm=max(0.0, min(r_lead, 0.95 * min(b.r_m_ohm, b.r_a_ohm))),
            **freed,
        )
    return out


def _free_stroke(stroke_mm: float, wire: WireParams, spring: float = 653.3) -> float:
    compliance = wire.length_m / (wire.area_m2 * wire.youngs_a_pa)
    return stroke_mm * 1e-3 * (1.0 + spring * compliance)


# ----------------------------------------------------------------- simulated figures


def _runs_needed(figs: Sequence[Figure]) -> set[tuple[str, float, float, bool]]:
    need = set()
    for f in figs:
        if f.quantity == "hold_max_mm":
            continue
        need.add((f.wire, f.heat_s, f.volts, True))
        if f.quantity == "pulse_delay_s":
            need.add((f.wire, f.heat_s, f.volts, False))
    return need


def simulate(
    wires: dict[str, WireParams], figs: Sequence[Figure], rig: RigParams | None = None
) -> dict[str, float]:
    """Simulated value of every figure (nan where the analysis fails)."""
    from smarig.analysis.cycle import cycle_figures
    from smarig.errors import SmarigError
    from smarig.plant import fastsim

    rig = RIG_PRESETS["sma1"] if rig is None else rig
    cache: dict[tuple[str, float, float, bool], Any] = {}
    pair = [wires[n] for n in WIRES]
    start = fastsim.settled(pair, rig)  # every pulsed run starts from the same idle state
    for key in _runs_needed(figs):
        wire, heat, volts, pulse = key
        if pulse:
            r = fastsim.binary(pair, rig, WIRES.index(wire), heat, volts, start=start)
        else:
            # the measurement-pulse comparison runs as `smarig run` does it: one wire,
            # with the pulse after a 90 s settle, without it from ambient
            r = fastsim.binary([wires[wire]], rig, 0, heat, volts, pulse_s=0.0, settle_s=0.0)
        try:
            cf = cycle_figures(r.t_s, r.disp_mm, 5.0, 5.0 + heat)
        except SmarigError:
            cf = None
        cache[key] = (r, cf)
    out: dict[str, float] = {}
    for f in figs:
        if f.quantity == "hold_max_mm":
            out[f.id] = hold_max_mm(wires[f.wire], rig, wires[WIRES[1 - WIRES.index(f.wire)]])
            continue
        r, cf = cache[(f.wire, f.heat_s, f.volts, True)]
        if f.quantity == "pulse_delay_s":
            r1, cf1 = fastsim_one_wire_pulse(wires[f.wire], rig, f.heat_s, f.volts)
            _, cf0 = cache[(f.wire, f.heat_s, f.volts, False)]
            out[f.id] = math.nan if (cf0 is None or cf1 is None) else cf1.mf_s - cf0.mf_s
            continue
        if cf is None:
            out[f.id] = math.nan
            continue
        if f.quantity == "dip_mm":
            t = r.t_s
            base = float(np.median(r.disp_mm[t < cf.heat_on_s]))
            sel = (t >= cf.heat_on_s) & (t <= cf.b_s + 0.5)
            out[f.id] = float(np.min(r.disp_mm[sel]) - base)
        elif f.quantity == "end_fall_ratio":
            from smarig.analysis.major_loop import end_fall_ratio

            k = WIRES.index(f.wire)
            out[f.id] = end_fall_ratio(r.t_s, r.r_ohm[:, k], cf.heat_on_s, cf.heat_off_s)
        elif f.quantity == "disp_at_mm":
            base = float(np.median(r.disp_mm[r.t_s < cf.heat_on_s]))
            out[f.id] = float(np.interp(cf.heat_on_s + f.at_s, r.t_s, r.disp_mm)) - base
        else:
            out[f.id] = float(getattr(cf, f.quantity))
    return out


#: Constant duties (of the 5 V supply) over which :func:`hold_max_mm` looks for the
#: largest held displacement, and how long each is held.
HOLD_DUTIES = tuple(np.round(np.arange(0.10, 0.5001, 0.025), 3))
HOLD_S = 90.0
#: The hottest steady mean wire temperature a hold may use, °C: the host's heat budget
#: stops a wire whose estimate reaches 120 °C (its default limit, docs/operating.md), and
#: a loop that holds needs room above its steady state for its excursions.
HOLD_MAX_TEMP_C = 110.0


def hold_curve_mm(
    wire: WireParams,
    rig: RigParams,
    other: WireParams | None = None,
    duties: Sequence[float] = HOLD_DUTIES,
    hold_s: float = HOLD_S,
) -> tuple[np.ndarray, np.ndarray]:
    """The displacement ``wire`` holds at each constant duty of ``duties`` (mm), and its
    mean temperature there (°C).

    The wire on the rig's spring (in series with ``other``, the rig's other wire, idle
    throughout), idled with the measurement pulse, is held at each duty (of the 5 V
    supply; the pulse on) for ``hold_s`` (about eight of its thermal time constants);
    the displacement at the end over the idle level is its steady contraction at that
    duty. All duties run in one kernel call, as copies of the wire: the wires of a rig
    are thermally independent, only the displacement couples them, and it is computed
    here for each copy with the idle other wire, as :func:`smarig.plant.fastsim.run`
    computes it for the rig.
    """
    from smarig.plant import fastsim, kernel

    d = np.asarray(duties, dtype=float)
    copies = [wire] * len(d)
    dt = 0.05
    o_out = None
    if other is not None:  # the idle other wire's settled state
        o_out = fastsim.settled([other], rig, dt)[3][0].copy()
    P, S, E, OUT = fastsim.settled(copies, rig, dt)
    rec = np.empty((1, len(d), kernel.NO))
    rec0 = OUT.copy()
    frac = fastsim.DEFAULT_PULSE_S / dt
    n = int(round(hold_s / dt))
    duty = np.broadcast_to(d * (1.0 - frac) + frac, (n, len(d)))
    kernel.run_wires(P, S, E, OUT, dt, np.ascontiguousarray(duty), n, rec)

    (c0,), (cd,) = fastsim.compliances([wire])
    # the idle other wire: its contraction, stiffening and compliance stay as settled
    u_o = cxo = c_o = 0.0
    if other is not None and o_out is not None:
        (c0_o,), (cd_o,) = fastsim.compliances([other])
        xo = float(o_out[kernel.O_XI])
        u_o, cxo, c_o = float(o_out[kernel.O_U]), cd_o * xo, c0_o + cd_o * xo

    def disp(o: np.ndarray) -> np.ndarray:
        xi, u = o[:, kernel.O_XI], o[:, kernel.O_U]
        return np.asarray(
            fastsim.series_displacement_mm(rig, u + u_o, cd * xi + cxo, c0 + cd * xi + c_o)
        )

    return np.asarray(disp(rec[0]) - disp(rec0)), rec[0, :, kernel.O_T].copy()


def hold_max_mm(
    wire: WireParams,
    rig: RigParams,
    other: WireParams | None = None,
    duties: Sequence[float] = HOLD_DUTIES,
    hold_s: float = HOLD_S,
    max_temp_c: float = HOLD_MAX_TEMP_C,
) -> float:
    """The largest displacement ``wire`` holds while heated no hotter than ``max_temp_c``.

    Over the duties of :func:`hold_curve_mm` whose steady mean temperature is at most
    ``max_temp_c``, and at the duty where it reaches ``max_temp_c`` (linear between the
    grid's duties); an interior best duty is refined by the vertex of the parabola
    through it and its two neighbours. It is what a displacement loop can ask of the
    wire for good: a hot austenitic wire is thermally longer, and its ends, cooled by the
    clamps, transform only once the middle is well above Af, so it is less than the
    wire's stroke.
    """
    held, temp = hold_curve_mm(wire, rig, other, duties, hold_s)
    ok = temp <= max_temp_c
    best = -math.inf
    if ok.any():
        idx = np.flatnonzero(ok)
        i = int(idx[np.argmax(held[idx])])
        best = float(held[i])
        if 0 < i < len(held) - 1 and ok[i - 1] and ok[i + 1]:
            ym, y0, yp = held[i - 1], held[i], held[i + 1]
            curv = ym - 2.0 * y0 + yp
            if curv < 0.0:
                best = float(y0 - (yp - ym) ** 2 / (8.0 * curv))
    above = np.flatnonzero(~ok)
    if len(above) and above[0] > 0 and ok[above[0] - 1]:  # the duty that reaches the cap
        j = int(above[0])
        f = (max_temp_c - temp[j - 1]) / (temp[j] - temp[j - 1])
        best = max(best, float(held[j - 1] + f * (held[j] - held[j - 1])))
    return best if math.isfinite(best) else math.nan


def fastsim_one_wire_pulse(
    wire: WireParams, rig: RigParams, heat: float, volts: float
) -> tuple[Any, Any]:
    from smarig.analysis.cycle import cycle_figures
    from smarig.errors import SmarigError
    from smarig.plant import fastsim

    r = fastsim.binary([wire], rig, 0, heat, volts)
    try:
        return r, cycle_figures(r.t_s, r.disp_mm, 5.0, 5.0 + heat)
    except SmarigError:
        return r, None


def residuals(values: dict[str, float], figs: Sequence[Figure]) -> np.ndarray:
    res = []
    for f in figs:
        v = values[f.id]
        if not math.isfinite(v):
            res.append(10.0)
        elif f.bound == "min":
            res.append(min(0.0, v - f.value) / f.tol)
        else:
            res.append((v - f.value) / f.tol)
    return np.array(res)


def fit(
    figs: Sequence[Figure],
    base: dict[str, WireParams],
    corners: dict[str, dict[str, float]],
    x0: np.ndarray | None = None,
    max_nfev: int = 400,
) -> tuple[np.ndarray, dict[str, WireParams]]:
    """Bounded least squares of the calibration figures ``figs``; returns (x, wires)."""
    from scipy.optimize import least_squares

    lo, hi, start = bounds()
    x0 = start if x0 is None else np.clip(x0, lo, hi)
    scale = hi - lo

    def fun(z: np.ndarray) -> np.ndarray:
        x = lo + z * scale
        try:
            ws = wires_from_x(x, base, corners)
        except PlantError:
            return np.full(len(figs), 10.0)
        return residuals(simulate(ws, figs), figs)

    z0 = (x0 - lo) / scale
    sol = least_squares(fun, z0, bounds=(0.0, 1.0), diff_step=2e-3, max_nfev=max_nfev, x_scale=1.0)
    x = lo + sol.x * scale
    global LAST_SOLUTION
    LAST_SOLUTION = sol
    return x, wires_from_x(x, base, corners)


LAST_SOLUTION: Any = None


def linear_loo(sol: Any) -> np.ndarray:
    """Leave-one-out residuals of a least-squares solution, linearised.

    For each row i, one Gauss-Newton step from the full fit with row i left out predicts
    row i's residual as r_i / (1 - h_ii), h the hat matrix J (J^T J)^+ J^T of the
    Jacobian at the solution (parameters at a bound left out). The exact refit without
    the row would cost one fit per row.
    """
    jac = np.asarray(sol.jac)
    free = np.asarray(sol.active_mask) == 0
    j = jac[:, free]
    hat = j @ np.linalg.pinv(j.T @ j) @ j.T
    h = np.diag(hat)
    out = np.asarray(sol.fun) / (1.0 - np.clip(h, 0.0, 0.999))
    # a row with leverage near 1 alone fixes a direction of the parameters: without it
    # that direction is not determined, and there is no prediction to give
    return np.where(h > LEVERAGE_MAX, np.nan, out)


#: Rows with a larger leverage get no leave-one-out prediction (shown as "-").
LEVERAGE_MAX = 0.9


def solve_lines(
    wires: dict[str, WireParams], corners: dict[str, dict[str, float]], iterations: int = 4
) -> dict[str, WireParams]:
    """Resistance lines of both wires through their corners (iterated with the thermal model)."""
    from smarig.plant.calibration import corner_resistances, run_binary, solve_resistance_lines

    ws = dict(wires)
    heat = {"sma1": 5.0, "sma2": 3.0}
    # The lines are solved at the corner states' mean temperature and fraction; the
    # tap resistance also has the node spread and the ends' lead term, so each pass
    # measures the corners on the sampled trace and corrects the targets by the error.
    adj = {w: dict.fromkeys(corners[w], 0.0) for w in WIRES}
    for _ in range(iterations):
        for w in WIRES:
            run = run_binary(w, heat[w], noise=False, wires=ws)
            meas = corner_resistances(run)
            for key in adj[w]:
                adj[w][key] += meas[key] - corners[w][key] if _ else 0.0
            target = {k: corners[w][k] - adj[w][k] for k in corners[w]}
            ws[w] = solve_resistance_lines(ws[w], run, target)
    return ws


def parse_variant(
    fix: Sequence[str] = (), bound: Sequence[str] = ()
) -> tuple[dict[str, Any], dict[str, tuple[float, float]]]:
    """``--fix KEY=VALUE`` and ``--bound NAME=LO:HI`` of a calibration variant, checked.

    ``--fix`` replaces a constant of :data:`FIXED`; ``--bound`` replaces the bounds of a
    fitted constant of :data:`SHARED` or :data:`PER_WIRE` (per wire: both wires'), or
    frees a number of :data:`FIXED` within them (fitted as a shared constant of both
    wires, starting from the presets' value). Raises PlantError naming the argument.
    """
    fixed: dict[str, Any] = {}
    for kv in fix:
        key, sep, val = kv.partition("=")
        key = key.strip()
        if not sep or key not in FIXED:
            raise PlantError(
                f"--fix {kv}: expected KEY=VALUE with KEY one of {', '.join(FIXED)}"
            )
        try:
            num = float(val)
        except ValueError:
            raise PlantError(f"--fix {kv}: {val!r} is not a number") from None
        if not math.isfinite(num):
            raise PlantError(f"--fix {kv}: expected a finite number")
        fixed[key] = int(num) if isinstance(FIXED[key], int) and num.is_integer() else num
    names = [n for n, *_ in SHARED + PER_WIRE] + _FREEABLE
    bounds_: dict[str, tuple[float, float]] = {}
    for kv in bound:
        key, sep, val = kv.partition("=")
        key = key.strip()
        if not sep or key not in names:
            raise PlantError(f"--bound {kv}: expected NAME=LO:HI with NAME one of {', '.join(names)}")
        if key in fixed:
            raise PlantError(f"--bound {kv}: {key} is also given to --fix: fix it or fit it")
        lo_s, sep2, hi_s = val.partition(":")
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            raise PlantError(f"--bound {kv}: expected two numbers LO:HI") from None
        if not (sep2 and math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise PlantError(f"--bound {kv}: expected LO:HI with LO < HI")
        bounds_[key] = (lo, hi)
    return fixed, bounds_


#: Constants of :data:`FIXED` that ``--bound`` may free (numbers; the mesh stays fixed).
_FREEABLE = ["conductivity_w_mk", "end_contact_w_k", "lead_heat_fraction", "lead_tcr_per_k",
             "latent_heat_j_kg", "end_frame_w_k"]


def _freed() -> list[tuple[str, float, float, float]]:
    """The rows of :data:`SHARED` a variant's ``--bound`` freed from :data:`FIXED`."""
    return [row for row in SHARED if row[0] in _FREEABLE]


def _start(name: str) -> float:
    """The start value of shared constant ``name``."""
    return next(x0 for n, _, _, x0 in SHARED if n == name)


@contextlib.contextmanager
def variant(fixed: dict[str, Any], bounds_: dict[str, tuple[float, float]]) -> Iterator[None]:
    """:data:`FIXED`, :data:`SHARED` and :data:`PER_WIRE` changed for the ``with`` block
    (a start value outside new bounds moves to their middle; a bounded constant of
    :data:`FIXED` leaves it and is fitted as the last of :data:`SHARED`), then restored."""
    saved = dict(FIXED), list(SHARED), list(PER_WIRE)
    try:
        FIXED.update(fixed)
        for n in _FREEABLE:
            if n in bounds_:
                lo, hi = bounds_[n]
                x0 = float(FIXED.pop(n))
                SHARED.append((n, lo, hi, x0 if lo <= x0 <= hi else 0.5 * (lo + hi)))
        for table in (SHARED, PER_WIRE):
            for i, (n, lo, hi, x0) in enumerate(table):
                if n in bounds_:
                    lo, hi = bounds_[n]
                    table[i] = (n, lo, hi, x0 if lo <= x0 <= hi else 0.5 * (lo + hi))
        yield
    finally:
        FIXED.clear()
        FIXED.update(saved[0])
        SHARED[:] = saved[1]
        PER_WIRE[:] = saved[2]


def run(
    loo: bool = True,
    max_nfev: int = 300,
    log: Callable[[str], None] = print,
    write: bool = True,
    docs: str | None = None,
    fix: Sequence[str] = (),
    bound: Sequence[str] = (),
    out_dir: str | Path | None = None,
) -> int:
    """The whole calibration (see the module docstring); returns 0.

    ``fix``/``bound`` (:func:`parse_variant`) fit a variant of the model; its presets go
    to ``out_dir`` (required for a variant: the shipped presets and the docs' tables are
    the shipped model's).
    """
    fixed, bounds_ = parse_variant(fix, bound)
    if (fixed or bounds_) and out_dir is None and write:
        raise PlantError(
            "--fix/--bound fit a variant: write its presets with --out-dir DIR (or --dry-run), "
            "not over the shipped ones"
        )
    if (fixed or bounds_) and docs:
        raise PlantError("--docs writes the shipped model's tables: not with --fix/--bound")
    with variant(fixed, bounds_):
        return _run(loo, max_nfev, log, write, docs, out_dir)


def _run(
    loo: bool,
    max_nfev: int,
    log: Callable[[str], None],
    write: bool,
    docs: str | None,
    out_dir: str | Path | None,
) -> int:
    from smarig.plant.params import PRESETS

    t0 = time.perf_counter()
    figs, doc = load_figures()
    corners = {w: doc["corners"][w] for w in WIRES}
    base = {w: replace(PRESETS[f"{w}_nodes"], name=w) for w in WIRES}
    cal = [f for f in figs if f.use == "calibration"]
    x, ws = fit(cal, base, corners, x0=_x_of(base, corners), max_nfev=max_nfev)
    sol = LAST_SOLUTION
    log(f"thermal fit: {time.perf_counter() - t0:.0f} s ({sol.nfev} evaluations)")
    ws = solve_lines(ws, corners)
    log(f"resistance lines: {time.perf_counter() - t0:.0f} s")
    vals = simulate(ws, figs)
    loo_vals: dict[str, float] = {}
    if loo:
        r_loo = linear_loo(sol)
        for f, r in zip(cal, r_loo, strict=True):
            loo_vals[f.id] = f.value + f.tol * float(r)
    ws["ch6"] = ch6_from_table(doc)
    table = markdown_table(figs, vals, loo_vals)
    params = "\n".join(f"  {n} = {v:.6g}" for n, v in zip(_names(), x, strict=True))
    log(table)
    log("fitted constants:\n" + params)
    log(f"total: {time.perf_counter() - t0:.0f} s")
    if out_dir is not None:
        log("constants:\n" + constants_table(ws, corners))
    if write:
        write_presets(ws, Path(out_dir) if out_dir is not None else PRESET_DIR)
        if out_dir is not None:
            log(f"presets written to {out_dir} (sma1_nodes.yaml, sma2_nodes.yaml, ch6.yaml)")
    if docs:
        replace_between_markers(Path(docs), table)
        replace_between_markers(Path(docs), constants_table(ws, corners), CONST_BEGIN, CONST_END)
    return 0


def _bare_r_ohm(wire: WireParams, corners: dict[str, dict[str, float]]) -> float:
    """The bare wire's martensite resistance of a fitted ``wire`` (sma1): its measured cold
    R_mf less its lead and contacts, as :func:`wires_from_x` splits it."""
    return corners["sma1"]["R_mf"] - wire.r_lead_ohm


def _x_of(
    wires: dict[str, WireParams], corners: dict[str, dict[str, float]]
) -> np.ndarray | None:
    """The parameter vector of presets that have the node structure (None: start from defaults)."""
    a, b = wires["sma1"], wires["sma2"]
    if a.n_nodes <= 1:  # a lumped wire: no node constants to start from
        return None
    x = [
        a.h0_w_m2k,
        a.h_slope_w_m2k2,
        a.alpha_a_per_k,
        a.alpha_m_per_k,
        _bare_r_ohm(a, corners),
        # a preset without a spread starts the fit from the table's start value, inside
        # the bounds
        a.ttr_spread_k if a.ttr_spread_k > 0.0 else _start("ttr_spread_k"),
    ]
    # constants a variant's --bound freed (the last of SHARED), from the presets' value
    # when it lies inside the bounds
    for n, lo, hi, x0 in _freed():
        v = float(getattr(a, n))
        x.append(v if lo <= v <= hi else x0)
    for w in (a, b):
        x += [
            w.as_c,
            w.af_c - w.as_c,
            w.as_c - w.ms_c,
            w.ms_c - w.mf_c,
            w.e_c - w.ms_c,
            _output_stroke(w),
            w.end_heat_capacity_j_k,
        ]
    return np.array(x)


def _output_stroke(wire: WireParams, spring: float = 653.3) -> float:
    compliance = wire.length_m / (wire.area_m2 * wire.youngs_a_pa)
    return wire.stroke_m * 1e3 / (1.0 + spring * compliance)


def _refit_keep_lines(
    figs: Sequence[Figure],
    ws: dict[str, WireParams],
    corners: dict[str, dict[str, float]],
    x: np.ndarray,
    nfev: int,
) -> tuple[np.ndarray, dict[str, WireParams]]:
    x2, w2 = fit(figs, ws, corners, x0=x, max_nfev=nfev)
    keep = ("r_m_ohm", "r_m_slope_ohm_k", "r_a_ohm", "r_a_slope_ohm_k")
    return x2, {w: replace(w2[w], **{k: getattr(ws[w], k) for k in keep}) for w in WIRES}


MARK_BEGIN = "<!-- calibrate-presets:begin -->"
MARK_END = "<!-- calibrate-presets:end -->"
CONST_BEGIN = "<!-- calibrate-presets:constants:begin -->"
CONST_END = "<!-- calibrate-presets:constants:end -->"


def constants_table(ws: dict[str, WireParams], corners: dict[str, dict[str, float]]) -> str:
    """The fitted constants of the node presets ``ws`` (sma1, sma2), with their bounds."""
    bnd = {n: (lo, hi) for n, lo, hi, _ in SHARED + PER_WIRE}
    a, b = ws["sma1"], ws["sma2"]

    def rng(name: str, scale: float = 1.0, fmt: str = "g") -> str:
        lo, hi = bnd[name]
        return f"{lo * scale:{fmt}}-{hi * scale:{fmt}}"

    rows = [
        ("h0 (W/(m^2 K)), h_slope (W/(m^2 K^2))", f"{a.h0_w_m2k:.1f}, {a.h_slope_w_m2k2:.3f}",
         f"{rng('h0_w_m2k')}, {rng('h_slope_w_m2k2')}"),
        ("alpha_A, alpha_M (1e-6 /K)",
         f"{a.alpha_a_per_k * 1e6:.1f}, {a.alpha_m_per_k * 1e6:.1f}",
         f"{rng('alpha_a_per_k', 1e6)}, {rng('alpha_m_per_k', 1e6)}"),
        ("bare wire R, martensite at 24 °C (ohm)", f"{_bare_r_ohm(a, corners):.3f}",
         rng("r_bare_ohm")),
        ("spread of the transformation temperatures along the wire, +- (K)",
         f"{a.ttr_spread_k:.2f}", rng("ttr_spread_k")),
    ]
    rows += [(f"{n} (freed by --bound)", f"{getattr(a, n):.4g}", f"{lo:g}-{hi:g}")
             for n, lo, hi, _ in _freed()]
    for label, w in (("sma1_nodes", a), ("sma2_nodes", b)):
        rows.append((f"{label}: As, Af, Ms, Mf, e (°C)",
                     f"{w.as_c:.1f}, {w.af_c:.1f}, {w.ms_c:.1f}, {w.mf_c:.1f}, {w.e_c:.1f}",
                     f"As {rng('as_c')}; Af - As {rng('d_af')}; As - Ms {rng('d_ms')}; "
                     f"Ms - Mf {rng('d_mf')}; e - Ms {rng('d_e')}"))
        rows.append((f"{label}: stroke (mm of output), end heat capacity (J/K), lead and "
                     "contacts (ohm)",
                     f"{_output_stroke(w):.3f}, {w.end_heat_capacity_j_k:.3f}, "
                     f"{w.r_lead_ohm:.3f}",
                     f"{rng('stroke_mm')}, {rng('end_heat_capacity_j_k')}; the rest of R_mf"))
    lines = ["| fitted constant | value | bounds |", "|---|---|---|"]
    lines += [f"| {n} | {v} | {r} |" for n, v, r in rows]
    fixed = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
                      for k, v in FIXED.items())
    return "\n".join(lines) + f"\n\nFixed (not fitted): {fixed}.\n"


def markdown_table(figs: Sequence[Figure], vals: dict[str, float], loo: dict[str, float]) -> str:
    """The calibration table: thesis, simulated (in-sample), leave-one-out, tolerance, within."""
    lines = [
        "| figure | source | use | thesis | simulated | leave-one-out | tolerance | within |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for f in figs:
        v = vals[f.id]
        d = 3 if f.quantity.endswith("_mm") else 2
        lo = loo.get(f.id)
        lo_s = "" if lo is None else ("-" if not math.isfinite(lo) else f"{lo:.{d}f}")
        if f.bound == "min":  # at least the thesis's value
            ok = math.isfinite(v) and v >= f.value - 1e-12
            thesis, tol_s = f"at least {f.value:.{d}f}", f"(scale {f.tol_text})"
        else:
            ok = math.isfinite(v) and abs(v - f.value) <= f.tol + 1e-12
            thesis, tol_s = f"{f.value:.{d}f}", f.tol_text
        lines.append(
            f"| {f.id} ({f.quantity}) | {f.source} | {f.use} | {thesis} | {v:.{d}f} | "
            f"{lo_s} | {tol_s} | {'yes' if ok else 'NO'} |"
        )
    return "\n".join(lines) + "\n"


def replace_between_markers(
    path: Path, table: str, begin: str = MARK_BEGIN, end: str = MARK_END
) -> None:
    text = path.read_text()
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        raise PlantError(f"{path}: markers {begin} ... {end} not found")
    path.write_text(text[: i + len(begin)] + "\n" + table + text[j:])


def write_presets(ws: dict[str, WireParams], where: Path = PRESET_DIR) -> None:
    import yaml

    where.mkdir(parents=True, exist_ok=True)
    for w, p in ws.items():
        if w in WIRES:  # the node wires are shipped beside the lumped sma1/sma2
            w = f"{w}_nodes"
            p = replace(p, name=w)
        d = {
            k: (
                float(v)
                if isinstance(v, (float, np.floating))
                else [float(x) for x in v]
                if isinstance(v, list)
                else v
            )
            for k, v in wire_to_dict(p).items()
        }
        text = (
            f"# {w}: written by `smarig calibrate-presets` from data/thesis_figures.yaml\n"
            "# (docs/simulator.md, Calibration). Do not edit by hand: re-run the command.\n"
        )
        (where / f"{w}.yaml").write_text(text + yaml.safe_dump(d, sort_keys=False))


def ch6_from_table(doc: dict[str, Any]) -> WireParams:
    """The ``ch6`` preset: the chapter 6 parameter table as printed (its lumped model)."""
    t = doc["ch6"]
    ts, tf = float(t["t_minor_s_c"]), float(t["t_minor_f_c"])
    loops = [tuple(map(float, x)) for x in t["loops"]]
    base = WireParams(
        name="ch6",
        ambient_c=float(t["ambient_c"]),
        density_kg_m3=float(t["density_kg_m3"]),
        specific_heat_j_kgk=float(t["specific_heat_j_kgk"]),
        latent_heat_j_kg=0.0,
        h0_w_m2k=float(t["h_w_m2k"]),
        h_slope_w_m2k2=0.0,
        as_c=float(t["as_c"]),
        af_c=float(t["af_c"]),
        ms_c=float(t["ms_c"]),
        mf_c=float(t["mf_c"]),
        q_c=float(t["q_c"]),
        e_c=float(t["e_c"]),
        t_minor_s_c=ts,
        t_minor_f_c=tf,
        ms_s_c=float(t["ms_s_c"]),
        ms_f_c=float(t["ms_f_c"]),
        ms_poly=tuple(float(v) for v in t["ms_poly"]),
        # NT_i of loops 2, 3, 4; j_s = j_f = 0 at the ends of the range
        increase_nt=(0.0, *[(ti - ts) / (tf - ts) for ti, _, _ in loops], 1.0),
        increase_j=(0.0, *[j for _, _, j in loops], 0.0),
        increase_drop_k=(0.0, *[ti - tii for ti, tii, _ in loops], 0.0),
        alpha_m_per_k=0.0,
        alpha_a_per_k=0.0,
        youngs_m_pa=50e9,
        youngs_a_pa=50e9,
        r_m_ohm=float(t["r_ohm"]),
        r_m_slope_ohm_k=0.0,
        r_a_ohm=float(t["r_ohm"]),
        r_a_slope_ohm_k=0.0,
    )
    # g of eq. 6-16 is the output displacement: the free stroke adds the spring's share
    return replace(base, stroke_m=_free_stroke(float(t["g_mm"]), base))
