"""Which WireParams a fit may move, their bounds and scales, and the default free set.

Names are WireParams fields; an element of a tuple field is ``field[k]``
(e.g. ``increase_j[2]``), and ``field[*]`` expands to its interior points
(the end points of the increase-stage tables are the thesis's j_s = j_f = 0).

Default free set (:func:`default_free`), from the base preset:

- thermal: ``h0_w_m2k``; ``h_slope_w_m2k2`` and ``latent_heat_j_kg`` when the
  base has them (> 0). The heat capacity (``specific_heat_j_kgk``,
  ``density_kg_m3``) stays fixed: with the temperature hidden, scaling the
  heat capacity, h, the latent-heat-free temperature rise and every
  transformation temperature together leaves displacement and resistance
  unchanged, so one of them must be known (rho c of NiTi is a material constant);
- transformation temperatures ``as_c, af_c, ms_c, mf_c``;
- minor loops: ``q_c`` (eq. 6-14; ``e_c`` follows so that q + e - Ms stays as
  in the base) and, for a base with the polynomial range (chapter 6 wire),
  ``ms_s_c, ms_f_c`` and the increase-stage ``increase_j[*]``;
- stroke factor ``stroke_m`` (g of eq. 6-16);
- for a node wire (``n_nodes`` > 1), the spread of the transformation
  temperatures along it, ``ttr_spread_k``; its ends' constants
  (``end_heat_capacity_j_k``, ``end_contact_w_k``, ``end_frame_w_k``), the
  conductivity and the lead's share of heat and temperature coefficient have
  bounds and may be freed by name;
- thermal expansion ``alpha_m_per_k`` when the base has it (the pre-stroke dip);
- resistance branches ``r_m_ohm, r_a_ohm`` and their slopes when the base has them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields, replace
from functools import lru_cache
from typing import Any

from smarig.fit.data import FitError
from smarig.plant import WireParams

TUPLE_FIELDS = ("ms_poly", "increase_nt", "increase_j", "increase_drop_k")
_NAME = re.compile(r"^([a-z_0-9]+)(?:\[(\d+|\*)\])?$")
_FIELDS = {f.name for f in fields(WireParams)}
_NOT_FITTABLE = {
    "name",
    "xi0",
    "ambient_c",
    "r_ref_c",
    "increase_nt",
    "t_minor_s_c",
    "t_minor_f_c",
    "diameter_m",
    "length_m",
    "n_nodes",
    "node_grading",
}


@dataclass(frozen=True)
class ParamSpec:
    """Bounds and scale of one free parameter.

    Attributes
    ----------
    name : str
        WireParams field, or ``field[k]`` for a tuple element.
    lower, upper : float
        Bounds, in the field's unit.
    scale : float
        Typical size of a change, same unit: the optimiser's variable scale,
        the finite-difference step (1e-3 scale) and the yardstick of the
        identifiability test.
    """

    name: str
    lower: float
    upper: float
    scale: float


def _temp(base: WireParams, x: float) -> tuple[float, float, float]:
    return (base.ambient_c - 15.0, max(x + 60.0, base.ambient_c + 80.0), 10.0)


def spec_for(name: str, base: WireParams) -> ParamSpec:
    """Bounds and scale of ``name`` around the base wire's value.

    Raises
    ------
    FitError
        Unknown field, a field that is not fitted (geometry, ambient), bad index.
    """
    field, idx = parse_name(name)
    x = get_value(base, name)
    temps = ("as_c", "af_c", "ms_c", "mf_c", "ms_s_c", "ms_f_c", "e_c")
    if field in temps:
        lo, hi, sc = _temp(base, x)
    elif field == "q_c":
        lo, hi, sc = -120.0, 60.0, 10.0
    elif field == "h0_w_m2k":
        lo, hi, sc = 2.0, 1000.0, max(abs(x), 10.0)
    elif field == "h_slope_w_m2k2":
        lo, hi, sc = 0.0, 10.0, max(abs(x), 0.2)
    elif field == "latent_heat_j_kg":
        lo, hi, sc = 0.0, 80e3, max(abs(x), 5e3)
    elif field in ("specific_heat_j_kgk", "density_kg_m3"):
        lo, hi, sc = 0.2 * x, 5.0 * x, abs(x)
    elif field == "stroke_m":
        lo, hi, sc = 0.05e-3, 5e-3, max(abs(x), 0.1e-3)
    elif field in ("alpha_m_per_k", "alpha_a_per_k"):
        lo, hi, sc = 0.0, 100e-6, max(abs(x), 5e-6)
    elif field in ("youngs_m_pa", "youngs_a_pa"):
        lo, hi, sc = 5e9, 200e9, abs(x)
    elif field in ("r_m_ohm", "r_a_ohm"):
        lo, hi, sc = 0.2 * x, 3.0 * x, 0.02
    elif field in ("r_m_slope_ohm_k", "r_a_slope_ohm_k"):
        lo, hi, sc = -5e-3, 5e-3, max(abs(x), 2e-4)
    elif field == "r_lead_ohm":
        lo, hi, sc = 0.0, 0.9 * min(base.r_m_ohm, base.r_a_ohm), 0.1
    elif field == "increase_j":
        lo, hi, sc = 0.0, 0.6, 0.05
    elif field == "increase_drop_k":
        lo, hi, sc = 0.0, 30.0, 2.0
    elif field == "ms_poly":
        lo, hi, sc = -100.0, 100.0, max(abs(x), 1.0)
    # the node wire's own constants (docs/simulator.md, Thermal): wide physical ranges
    elif field == "end_heat_capacity_j_k":
        lo, hi, sc = 0.01, 5.0, max(abs(x), 0.05)
    elif field in ("end_contact_w_k", "end_frame_w_k"):
        lo, hi, sc = 1e-4, 5.0, max(abs(x), 0.01)
    elif field == "conductivity_w_mk":
        lo, hi, sc = 1.0, 50.0, max(abs(x), 5.0)
    elif field == "ttr_spread_k":
        lo, hi, sc = 0.0, 20.0, 1.0
    elif field == "lead_heat_fraction":
        lo, hi, sc = 0.0, 1.0, 0.1
    elif field == "lead_tcr_per_k":
        lo, hi, sc = 0.0, 0.01, 1e-3
    else:
        raise FitError(f"free parameter {name!r}: no bounds known for field {field!r}")
    lo, hi = min(lo, x), max(hi, x)
    return ParamSpec(name, float(lo), float(hi), float(sc))


@lru_cache(maxsize=256)
def parse_name(name: str) -> tuple[str, int | None]:
    """``"increase_j[2]"`` -> ("increase_j", 2); ``"h0_w_m2k"`` -> ("h0_w_m2k", None)."""
    m = _NAME.match(name.strip())
    if not m or m.group(1) not in _FIELDS:
        raise FitError(
            f"free parameter {name!r}: expected a WireParams field name "
            f"(or field[k] for {', '.join(TUPLE_FIELDS)})"
        )
    field, idx = m.group(1), m.group(2)
    if field in _NOT_FITTABLE:
        raise FitError(
            f"free parameter {name!r}: {field} is measured or structural, not fitted "
            f"(set it in the base preset instead)"
        )
    if (idx is None) != (field not in TUPLE_FIELDS):
        raise FitError(
            f"free parameter {name!r}: expected an index [k] exactly for tuple fields "
            f"{', '.join(TUPLE_FIELDS)}"
        )
    if idx == "*":
        return field, -1
    return field, (None if idx is None else int(idx))


def expand(names: list[str], base: WireParams) -> list[str]:
    """Expand ``field[*]`` to the interior indices of the tuple, drop duplicates, check indices."""
    out: list[str] = []
    for n in names:
        field, idx = parse_name(n)
        if idx == -1:
            k = len(getattr(base, field))
            items = (
                [f"{field}[{i}]" for i in range(1, k - 1)]
                if field != "ms_poly"
                else [f"{field}[{i}]" for i in range(k)]
            )
        else:
            items = [n.strip()]
            if idx is not None and not 0 <= idx < len(getattr(base, field)):
                raise FitError(
                    f"free parameter {n!r}: index out of range 0..{len(getattr(base, field)) - 1}"
                )
        for it in items:
            if it not in out:
                out.append(it)
    if base.t_minor_s_c is None:
        bad = [
            n
            for n in out
            if parse_name(n)[0] in ("ms_s_c", "ms_f_c", "ms_poly", "increase_j", "increase_drop_k")
        ]
        if bad:
            raise FitError(
                f"free parameters {bad}: the base wire has no minor-loop polynomial range "
                f"(t_minor_s_c is None), so they have no effect"
            )
    return out


def get_value(wire: WireParams, name: str) -> float:
    field, idx = parse_name(name)
    v = getattr(wire, field)
    return float(v[idx]) if idx is not None and idx >= 0 else float(v)


def default_free(base: WireParams) -> list[str]:
    """The documented default free set for a base wire (module docstring)."""
    names = ["h0_w_m2k"]
    if base.h_slope_w_m2k2 > 0:
        names.append("h_slope_w_m2k2")
    if base.latent_heat_j_kg > 0:
        names.append("latent_heat_j_kg")
    names += ["as_c", "af_c", "ms_c", "mf_c", "q_c"]
    if base.t_minor_s_c is not None:
        names += ["ms_s_c", "ms_f_c", "increase_j[*]"]
    names.append("stroke_m")
    if base.n_nodes > 1:
        # a node wire: the spread of the transformation temperatures along it rounds the
        # stroke's corners, and two binary runs determine it (docs/fitting.md)
        names.append("ttr_spread_k")
    if base.alpha_m_per_k > 0:
        names.append("alpha_m_per_k")
    names += ["r_m_ohm", "r_a_ohm"]
    if base.r_m_slope_ohm_k != 0:
        names.append("r_m_slope_ohm_k")
    if base.r_a_slope_ohm_k != 0:
        names.append("r_a_slope_ohm_k")
    return expand(names, base)


def apply(base: WireParams, names: list[str], values: Any) -> WireParams:
    """The base wire with ``names`` set to ``values``, keeping it valid.

    Ordering the plant requires is kept by nudging, not by failing:
    af >= as + 0.5 K, ms <= as, mf <= ms - 0.5 K, ms_f <= ms_s. Unless
    ``e_c`` is itself free, it follows ``ms_c`` and ``q_c`` so that q + e - Ms
    keeps its base value (q + e = Ms makes a full loop's MS_i the major Ms).
    """
    scalars: dict[str, float] = {}
    tuples: dict[str, list[float]] = {}
    for n, v in zip(names, values, strict=True):
        field, idx = parse_name(n)
        if idx is None:
            scalars[field] = float(v)
        else:
            tuples.setdefault(field, list(getattr(base, field)))[idx] = float(v)
    if "e_c" not in scalars and ("q_c" in scalars or "ms_c" in scalars):
        dq = scalars.get("q_c", base.q_c) - base.q_c
        dms = scalars.get("ms_c", base.ms_c) - base.ms_c
        scalars["e_c"] = base.e_c + dms - dq
    as_c = scalars.get("as_c", base.as_c)
    if scalars.get("af_c", base.af_c) < as_c + 0.5:
        scalars["af_c"] = as_c + 0.5
    ms = min(scalars.get("ms_c", base.ms_c), as_c)
    if "ms_c" in scalars or ms != base.ms_c:
        scalars["ms_c"] = ms
    if scalars.get("mf_c", base.mf_c) > ms - 0.5:
        scalars["mf_c"] = ms - 0.5
    if "ms_s_c" in scalars or "ms_f_c" in scalars:
        s, f = scalars.get("ms_s_c", base.ms_s_c), scalars.get("ms_f_c", base.ms_f_c)
        if f > s:
            scalars["ms_s_c"] = scalars["ms_f_c"] = 0.5 * (s + f)
    over: dict[str, Any] = dict(scalars)
    over.update({k: tuple(v) for k, v in tuples.items()})
    return replace(base, **over)


# Kind of each field under the hidden-temperature scaling (module Coordinates).
_SCALING = {
    "h0_w_m2k": "log",
    "as_c": "temp",
    "af_c": "temp",
    "ms_c": "temp",
    "mf_c": "temp",
    "ms_s_c": "temp",
    "ms_f_c": "temp",
    "e_c": "temp",
    "q_c": "mul",
    "increase_drop_k": "mul",
    "h_slope_w_m2k2": "div2",
    "r_m_slope_ohm_k": "div",
    "r_a_slope_ohm_k": "div",
    "alpha_m_per_k": "div",
    "alpha_a_per_k": "div",
    "ttr_spread_k": "mul",
}


@dataclass(frozen=True)
class Coordinates:
    """The optimiser's coordinates u for free physical parameters x.

    With the temperature hidden, a wire whose convection is k times larger heats
    k times less above ambient; with the transformation temperatures' distances
    to ambient (and q, the increase-stage drops) divided by k, the resistance
    and expansion slopes multiplied by k and h_slope by k^2, the quasi-static
    response is the same. Only the dynamics (heat capacity over convection)
    tell these wires apart, so in physical coordinates the fit walks a long,
    curved, narrow valley. When ``h0_w_m2k`` is free, the optimiser works in
    coordinates along that valley instead: u_h = ln(h0 / h0_base), k = h0 / h0_base,
    u = T_amb + (X - T_amb) k for temperatures X, u = q k, drop k, slope / k,
    alpha / k, h_slope / k^2; every other parameter is its own coordinate.
    Without h0 free, u = x.
    """

    names: tuple[str, ...]
    ambient_c: float
    h0_ref: float
    specs: tuple[ParamSpec, ...]

    @property
    def _ih(self) -> int | None:
        return self.names.index("h0_w_m2k") if "h0_w_m2k" in self.names else None

    def _kind(self, j: int) -> str:
        if self._ih is None:
            return "id"
        return _SCALING.get(parse_name(self.names[j])[0], "id")

    def to_internal(self, x: Any) -> Any:
        import numpy as np

        x = np.asarray(x, dtype=float)
        ih = self._ih
        k = 1.0 if ih is None else x[ih] / self.h0_ref
        u = x.copy()
        for j in range(len(self.names)):
            kind = self._kind(j)
            if kind == "log":
                u[j] = np.log(k)
            elif kind == "temp":
                u[j] = self.ambient_c + (x[j] - self.ambient_c) * k
            elif kind == "mul":
                u[j] = x[j] * k
            elif kind == "div":
                u[j] = x[j] / k
            elif kind == "div2":
                u[j] = x[j] / k**2
        return u

    def to_physical(self, u: Any) -> Any:
        import numpy as np

        u = np.asarray(u, dtype=float)
        ih = self._ih
        k = 1.0 if ih is None else float(np.exp(u[ih]))
        x = u.copy()
        for j, spec in enumerate(self.specs):
            kind = self._kind(j)
            if kind == "log":
                x[j] = self.h0_ref * k
            elif kind == "temp":
                x[j] = self.ambient_c + (u[j] - self.ambient_c) / k
            elif kind == "mul":
                x[j] = u[j] / k
            elif kind == "div":
                x[j] = u[j] * k
            elif kind == "div2":
                x[j] = u[j] * k**2
            x[j] = min(max(x[j], spec.lower), spec.upper)
        return x

    def bounds_scales(self) -> tuple[Any, Any, Any]:
        """Internal (lower, upper, scale) arrays (the physical ones at k = 1; ln bounds for h0)."""
        import numpy as np

        lo = np.array([s.lower for s in self.specs])
        hi = np.array([s.upper for s in self.specs])
        sc = np.array([s.scale for s in self.specs])
        ih = self._ih
        if ih is not None:
            lo[ih], hi[ih] = np.log(lo[ih] / self.h0_ref), np.log(hi[ih] / self.h0_ref)
            sc[ih] = 0.1
        return lo, hi, sc

    def jacobian(self, u: Any) -> Any:
        """dx/du at ``u`` (central differences of the map; no replays)."""
        import numpy as np

        _, _, sc = self.bounds_scales()
        n = len(self.names)
        m = np.zeros((n, n))
        for j in range(n):
            h = 1e-6 * sc[j]
            up, dn = np.array(u, dtype=float), np.array(u, dtype=float)
            up[j] += h
            dn[j] -= h
            m[:, j] = (self.to_physical(up) - self.to_physical(dn)) / (2 * h)
        return m
