"""Parameters of the simulated rig: one :class:`WireParams` per SMA wire, one :class:`RigParams`.

Units are SI throughout (m, kg, s, W, J, ohm, N, Pa, V), except temperatures,
which are in degrees Celsius (suffix ``_c``) because every transformation
temperature of the thesis is quoted in °C; temperature *differences* are in K.

Presets (``PRESETS`` / :func:`preset`):

- ``sma1``, ``sma2``: the two 0.5 mm x 140 mm wires of chapters 3-5 (24 °C
  ambient). Thermal and kinetic constants calibrated against the thesis's
  chapter 3 and 4 tables (docs/simulator.md).
- ``sma1_nodes``, ``sma2_nodes``: the same wires as 24 nodes between two ends
  (clamps and crimps), calibrated by ``smarig calibrate-presets``.
- ``lumped``: the lumped SMA1 (eq. 6-1), kept for comparison.
- ``ch6``: the chapter 6 parameter table (22 °C ambient, h = 165 W/(m^2 K),
  R = 1 ohm, no latent heat, the minor-loop polynomial and increase stage).

Rig presets (``RIG_PRESETS`` / :func:`rig_preset`) carry the spring, the
pretension (3.27 N for ``sma1``/``sma2``, 2.75 N for ``ch6``), the circuit and
the sensor constants the host needs to convert counts to physical units.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from smarig.errors import PlantError
from smarig.types import SUPPLY_V


@dataclass(frozen=True)
class WireParams:
    """Physical parameters of one SMA wire and its air.

    Attributes
    ----------
    name : str
        Label (the preset name by default).
    ambient_c : float, °C
        Still-air temperature around the wire; rest state is martensite at it.
    diameter_m, length_m : float, m
        Wire diameter and active length.
    density_kg_m3 : float, kg/m^3
    specific_heat_j_kgk : float, J/(kg K)
    latent_heat_j_kg : float, J/kg
        Transformation heat, absorbed on M -> A, released on A -> M (0 = thesis ch. 6).
    h0_w_m2k : float, W/(m^2 K)
        Free-convection coefficient at ambient.
    h_slope_w_m2k2 : float, W/(m^2 K^2)
        Increase of h per kelvin above ambient (free convection and radiation grow with
        the temperature difference): h(T) = h0 + h_slope (T - T_amb).
    as_c, af_c, ms_c, mf_c : float, °C
        Major-loop transformation temperatures (eqs. 6-4, 6-5).
    q_c, e_c : float, °C
        Eq. 6-14: martensite start of a loop outside the polynomial range,
        MS_i = q xi_h(T_i) + e. q + e should equal ms_c.
    t_minor_s_c, t_minor_f_c : float or None, °C
        Peak-temperature range of eqs. 6-10..6-13 (polynomial MS_i and increase
        stage); None disables the range (only eq. 6-14 is used).
    ms_s_c, ms_f_c : float, °C
        MS_i at the ends of that range (eq. 6-13).
    ms_poly : tuple of float
        m4, m3, m2, m1, m0 of eq. 6-12 (NT_MSi as a polynomial of NT_i).
    increase_nt, increase_j, increase_drop_k : tuple of float
        Increase stage (eqs. 6-7, 6-8, 6-11) as points over NT_i, linearly
        interpolated: j_i (fraction gained on cooling) and T_i - T_ii (K).
    stroke_m : float, m
        Free transformation contraction of the wire at xi = 1 (g of eq. 6-16, before
        the elastic and thermal terms).
    alpha_m_per_k, alpha_a_per_k : float, 1/K
        Linear thermal expansion of martensite and austenite (the pre-stroke dip).
    youngs_m_pa, youngs_a_pa : float, Pa
        Young's moduli (Reuss mix by phase); the wire stiffens as it transforms.
    r_ref_c : float, °C
        Reference temperature of the resistance lines.
    r_m_ohm, r_m_slope_ohm_k, r_a_ohm, r_a_slope_ohm_k : float, ohm and ohm/K
        Effective tap-to-tap resistance (wire plus leads and contacts):
        R = xi R_A(T) + (1 - xi) R_M(T), R_X(T) = r_x + slope_x (T - r_ref_c).
    r_lead_ohm : float, ohm
        Part of that tap-to-tap resistance that is leads, crimps and contacts: it
        carries the current but its heat does not reach the active wire, so the
        wire is heated by I^2 (R - r_lead_ohm).
    xi0 : float
        Initial austenite fraction (0 = rest, martensite).
    n_nodes : int
        Wire nodes along the length (1: the lumped wire of eq. 6-1).
    conductivity_w_mk : float, W/(m K)
        Axial thermal conductivity of the wire (conduction between nodes and to the ends).
    end_heat_capacity_j_k : float, J/K
        Heat capacity of each end (clamp, crimp and the wire inside it); 0 = no end
        nodes (the lead heat is then dropped, as in the lumped model).
    end_contact_w_k : float, W/K
        Conductance between the wire and its end node (crimp contact).
    end_frame_w_k : float, W/K
        Conductance from each end node to the frame and the air (at ambient).
    lead_heat_fraction : float
        Fraction of the lead/contact resistance that sits at the wire's ends
        (crimps, clamps, the wire inside them): its Joule heat goes into the end
        nodes (half each) and its resistance follows their temperature with
        ``lead_tcr_per_k``. The rest (copper leads away from the wire) stays at
        ambient. Used only with end nodes.
    lead_tcr_per_k : float, 1/K
        Temperature coefficient of the end part of ``r_lead_ohm`` (copper 3.9e-3).
    ttr_spread_k : float, K
        Spread of the transformation temperatures along the wire: node k's As, Af,
        Ms, Mf, e and polynomial range are the wire's plus an offset, the offsets
        evenly spread over +-ttr_spread_k in an order unrelated to the position
        (``kernel.node_shifts``). 0: every node transforms at the same temperatures.
        Needs ``n_nodes`` > 1.
    node_grading : float
        Length ratio of neighbouring wire nodes from each end towards the middle
        (``kernel.node_lengths``): node k's length grows as node_grading ** min(k,
        n_nodes - 1 - k), so the nodes are short at the clamps, where the ends cool
        the wire over a few millimetres, and long in the middle. 1.0 (the default):
        equal nodes. Each node's heat capacity, latent heat, surface, Joule share,
        conductances and share of the outputs follow its length, and the
        transformation-temperature offsets are spread by length.
    """

    name: str = "wire"
    ambient_c: float = 24.0
    diameter_m: float = 0.5e-3
    length_m: float = 0.140
    density_kg_m3: float = 6500.0
    specific_heat_j_kgk: float = 836.8
    latent_heat_j_kg: float = 24.2e3
    h0_w_m2k: float = 48.0
    h_slope_w_m2k2: float = 0.38
    as_c: float = 62.0
    af_c: float = 81.0
    ms_c: float = 48.0
    mf_c: float = 30.0
    q_c: float = -12.0
    e_c: float = 60.0
    t_minor_s_c: float | None = None
    t_minor_f_c: float | None = None
    ms_s_c: float = 51.1
    ms_f_c: float = 28.9
    ms_poly: tuple[float, ...] = (5.24, -12.80, 11.50, -4.94, 1.00)
    increase_nt: tuple[float, ...] = (0.0, 1.0)
    increase_j: tuple[float, ...] = (0.0, 0.0)
    increase_drop_k: tuple[float, ...] = (0.0, 0.0)
    stroke_m: float = 0.90e-3
    alpha_m_per_k: float = 11e-6
    alpha_a_per_k: float = 5e-6
    youngs_m_pa: float = 28e9
    youngs_a_pa: float = 70e9
    r_ref_c: float = 24.0
    r_m_ohm: float = 1.515
    r_m_slope_ohm_k: float = 5.3e-4
    r_a_ohm: float = 1.46
    r_a_slope_ohm_k: float = 2e-4
    r_lead_ohm: float = 0.0
    xi0: float = 0.0
    n_nodes: int = 1
    conductivity_w_mk: float = 18.0
    end_heat_capacity_j_k: float = 0.0
    end_contact_w_k: float = 0.05
    end_frame_w_k: float = 0.01
    lead_heat_fraction: float = 0.3
    lead_tcr_per_k: float = 3.9e-3
    ttr_spread_k: float = 0.0
    node_grading: float = 1.0

    def __post_init__(self) -> None:
        where = f"WireParams({self.name!r})"
        positive = (
            "diameter_m",
            "length_m",
            "density_kg_m3",
            "specific_heat_j_kgk",
            "h0_w_m2k",
            "youngs_m_pa",
            "youngs_a_pa",
            "r_m_ohm",
            "r_a_ohm",
        )
        for key in positive:
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise PlantError(f"{where}: {key}: expected a positive number, got {value!r}")
        for f in fields(self):
            value = getattr(self, f.name)
            items = value if isinstance(value, (list, tuple)) else (value,)
            if any(isinstance(v, float) and not math.isfinite(v) for v in items):
                # a nan or an inf runs silently into every output of the plant
                raise PlantError(f"{where}: {f.name}: expected finite numbers, got {value!r}")
        if not 0.0 <= self.r_lead_ohm < min(self.r_m_ohm, self.r_a_ohm):
            raise PlantError(
                f"{where}: r_lead_ohm: expected 0 <= r_lead_ohm < r_m_ohm, r_a_ohm, got {self.r_lead_ohm}"
            )
        if not (math.isfinite(self.ttr_spread_k) and self.ttr_spread_k >= 0.0):
            raise PlantError(f"{where}: ttr_spread_k: expected a number >= 0, got {self.ttr_spread_k}")
        if self.ttr_spread_k > 0.0 and self.n_nodes < 2:
            raise PlantError(f"{where}: ttr_spread_k needs a wire of nodes (n_nodes >= 2)")
        if self.latent_heat_j_kg < 0 or self.h_slope_w_m2k2 < 0:
            raise PlantError(f"{where}: latent_heat_j_kg and h_slope_w_m2k2 must be >= 0")
        if not (self.as_c < self.af_c):
            raise PlantError(f"{where}: expected as_c < af_c, got {self.as_c} and {self.af_c}")
        if not (self.mf_c < self.ms_c <= self.as_c):
            raise PlantError(
                f"{where}: expected mf_c < ms_c <= as_c, got {self.mf_c}, {self.ms_c}, {self.as_c}"
            )
        if (self.t_minor_s_c is None) != (self.t_minor_f_c is None):
            raise PlantError(f"{where}: t_minor_s_c and t_minor_f_c must both be set or both None")
        if (self.t_minor_s_c is not None and self.t_minor_f_c is not None
                and not (self.t_minor_s_c < self.t_minor_f_c)):
            raise PlantError(
                f"{where}: expected t_minor_s_c < t_minor_f_c, got {self.t_minor_s_c}, {self.t_minor_f_c}"
            )
        n = len(self.increase_nt)
        if n < 2 or len(self.increase_j) != n or len(self.increase_drop_k) != n:
            raise PlantError(
                f"{where}: increase_nt, increase_j, increase_drop_k: expected equal lengths >= 2, "
                f"got {len(self.increase_nt)}, {len(self.increase_j)}, {len(self.increase_drop_k)}"
            )
        if any(b <= a for a, b in zip(self.increase_nt, self.increase_nt[1:], strict=False)):
            raise PlantError(
                f"{where}: increase_nt: expected increasing values, got {self.increase_nt}"
            )
        if len(self.ms_poly) != 5:
            raise PlantError(
                f"{where}: ms_poly: expected 5 coefficients m4..m0, got {self.ms_poly}"
            )
        if (
            isinstance(self.n_nodes, bool)
            or not isinstance(self.n_nodes, int)
            or not 1 <= self.n_nodes <= 64
        ):
            raise PlantError(f"{where}: n_nodes: expected an integer 1..64, got {self.n_nodes!r}")
        g = self.node_grading
        if not (isinstance(g, (int, float)) and not isinstance(g, bool) and 1.0 <= g <= 4.0):
            raise PlantError(f"{where}: node_grading: expected a number in [1, 4], got {g!r}")
        for key in ("conductivity_w_mk", "end_contact_w_k", "end_frame_w_k"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise PlantError(f"{where}: {key}: expected a positive number, got {value!r}")
        if not 0.0 <= self.lead_heat_fraction <= 1.0:
            raise PlantError(
                f"{where}: lead_heat_fraction: expected a fraction in [0, 1], got {self.lead_heat_fraction!r}"
            )
        for key in ("end_heat_capacity_j_k", "lead_tcr_per_k"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise PlantError(f"{where}: {key}: expected a number >= 0, got {value!r}")
        if not 0.0 <= self.xi0 <= 1.0:
            raise PlantError(f"{where}: xi0: expected a fraction in [0, 1], got {self.xi0}")

    # Derived geometry, used by every module.
    @property
    def area_m2(self) -> float:
        """Cross-section, m^2."""
        return math.pi * self.diameter_m**2 / 4.0

    @property
    def surface_m2(self) -> float:
        """Convective surface, m^2."""
        return math.pi * self.diameter_m * self.length_m

    @property
    def mass_kg(self) -> float:
        """Wire mass, kg."""
        return self.density_kg_m3 * self.area_m2 * self.length_m

    @property
    def heat_capacity_j_k(self) -> float:
        """Lumped heat capacity rho c V, J/K."""
        return self.mass_kg * self.specific_heat_j_kgk


@dataclass(frozen=True)
class RigParams:
    """Circuit, mechanics and sensors of the bench (shared by all wires of a rig).

    Attributes
    ----------
    supply_v : float, V
        Heating supply (also the tap v1 level and the ADC reference source).
    r_shunt_ohm : float, ohm
        Current-sensing shunt below each wire (eq. 3-1).
    r_ds_on_ohm : float, ohm
        MOSFET (2SK2232) on-resistance, below the shunt (v3 = I r_ds_on).
    r_series_ohm : float, ohm
        Any other series resistance outside the taps (supply leads); 0 by default.
    spring_n_per_m : float, N/m
        Bias spring stiffness.
    pretension_n : float, N
        Spring force at rest.
    adc_vref_v : float, V
        ADC reference; counts = round(1023 v / adc_vref_v), clipped 0..1023.
    adc_max_count : int
        Top count of the 10-bit ADC.
    laser_mm_per_v : float, mm/V
        Laser displacement sensor scale (contraction = voltage rises).
    laser_zero_v : float, V
        Laser output at the rest position.
    laser_min_v, laser_max_v : float, V
        Output range seen at the ADC pin (the 0..3 V window of the meter's ±3 V).
    load_n_per_v : float, N/V
        Load-cell amplifier scale.
    load_zero_v : float, V
        Amplifier output at zero force.
    tap_noise_v, laser_noise_v, load_noise_v : float, V
        Standard deviation of Gaussian noise on each analog reading (before the ADC).
    max_substep_s : float, s
        Longest internal integration step.
    """

    supply_v: float = SUPPLY_V
    r_shunt_ohm: float = 1.1
    r_ds_on_ohm: float = 0.08
    r_series_ohm: float = 0.0
    spring_n_per_m: float = 653.3
    pretension_n: float = 3.27
    adc_vref_v: float = 5.0
    adc_max_count: int = 1023
    laser_mm_per_v: float = 1.0
    laser_zero_v: float = 0.5
    laser_min_v: float = 0.0
    laser_max_v: float = 3.0
    load_n_per_v: float = 2.0
    load_zero_v: float = 0.25
    tap_noise_v: float = 0.003
    laser_noise_v: float = 0.0015
    load_noise_v: float = 0.003
    max_substep_s: float = 0.05

    def __post_init__(self) -> None:
        for key in (
            "supply_v",
            "r_shunt_ohm",
            "adc_vref_v",
            "laser_mm_per_v",
            "load_n_per_v",
            "max_substep_s",
        ):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise PlantError(f"RigParams: {key}: expected a positive number, got {value!r}")
        for key in (
            "r_ds_on_ohm",
            "r_series_ohm",
            "spring_n_per_m",
            "pretension_n",
            "tap_noise_v",
            "laser_noise_v",
            "load_noise_v",
        ):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise PlantError(f"RigParams: {key}: expected a number >= 0, got {value!r}")


def _coerce(values: dict[str, Any], where: str) -> dict[str, Any]:
    """Turn YAML lists into the tuples WireParams expects."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        if key in ("ms_poly", "increase_nt", "increase_j", "increase_drop_k"):
            if not isinstance(value, (list, tuple)):
                raise PlantError(f"{where}: {key}: expected a list of numbers, got {value!r}")
            value = tuple(float(v) for v in value)
        out[key] = value
    return out


_PRESET_DIR = Path(__file__).resolve().parent / "data" / "presets"


def _data_preset(name: str) -> WireParams:
    """A preset written by ``smarig calibrate-presets`` (data/presets/NAME.yaml)."""
    import yaml

    path = _PRESET_DIR / f"{name}.yaml"
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise PlantError(f"{path}: cannot read the {name} preset: {exc}") from exc
    return replace(WireParams(), **_coerce(dict(data), str(path)))


SMA1 = WireParams(
    # Fitted to the thesis's chapter 3 tables with the measurement pulse on and the
    # rig settled (docs/simulator.md); resistance lines solved through the chapter 4 corners.
    name="sma1",
    ambient_c=24.0,
    h0_w_m2k=46.2,
    h_slope_w_m2k2=0.200,
    as_c=61.4,
    af_c=80.0,
    ms_c=57.2,
    mf_c=35.4,
    q_c=57.2 - 74.5,
    e_c=74.5,
    stroke_m=0.845e-3,
    alpha_m_per_k=15.6e-6,
    alpha_a_per_k=2.76e-6,
    r_lead_ohm=0.633,
    r_m_ohm=1.5107,
    r_m_slope_ohm_k=6.73e-4,
    r_a_ohm=1.4498,
    r_a_slope_ohm_k=4.81e-4,
)


#: Eq. 6-1's lumped wire (one temperature, no end nodes, lead heat dropped) with the
#: SMA1 constants it was calibrated to before the wire had nodes and ends (fitted by
#: hand to the chapter 3 tables; docs/simulator.md). Not re-derived: kept so that results
#: can be compared with the one-temperature model. It is SMA1's constants by name.
LUMPED = replace(SMA1, name="lumped")

SMA2 = replace(
    SMA1,
    # Same wire type and air as SMA1; fitted to the SMA2 row of the thesis's chapter 3 cycle table
    # with SMA1's values as prior (docs/simulator.md).
    name="sma2",
    as_c=70.9,
    af_c=80.0,
    ms_c=53.5,
    mf_c=38.6,
    q_c=53.5 - 79.4,
    e_c=79.4,
    stroke_m=0.70e-3,
    alpha_m_per_k=3.2e-6,
    r_lead_ohm=0.254,
    r_m_ohm=1.4052,
    r_m_slope_ohm_k=8.67e-4,
    r_a_ohm=1.3196,
    r_a_slope_ohm_k=1.239e-3,
)

#: The node wires (docs/simulator.md): 24 nodes between two ends, written by
#: ``smarig calibrate-presets``. Not yet the defaults: the closed-loop constants
#: re-derived on them do not yet meet every PRFC floor (docs/simulator.md).
SMA1_NODES = _data_preset("sma1_nodes")
SMA2_NODES = _data_preset("sma2_nodes")
CH6 = _data_preset("ch6")

PRESETS: dict[str, WireParams] = {
    "sma1": SMA1,
    "sma2": SMA2,
    "ch6": CH6,
    "lumped": LUMPED,
    "sma1_nodes": SMA1_NODES,
    "sma2_nodes": SMA2_NODES,
}

RIG_PRESETS: dict[str, RigParams] = {
    "sma1": RigParams(pretension_n=3.27),
    "sma2": RigParams(pretension_n=3.27),
    "ch6": RigParams(pretension_n=2.75),
    "lumped": RigParams(pretension_n=3.27),
    "sma1_nodes": RigParams(pretension_n=3.27),
    "sma2_nodes": RigParams(pretension_n=3.27),
}

_WIRE_FIELDS = {f.name: f for f in fields(WireParams)}
_RIG_FIELDS = {f.name: f for f in fields(RigParams)}


def preset(name: str, **overrides: Any) -> WireParams:
    """Return the wire preset ``name`` with keyword overrides applied.

    Parameters
    ----------
    name : str
        One of ``PRESETS`` (``sma1``, ``sma2``, ``ch6``), or ``file:PATH`` for a
        preset file written by ``smarig fit`` (read by :func:`load_preset_file`).
    **overrides
        WireParams fields, e.g. ``ambient_c=22`` (°C).

    Raises
    ------
    PlantError
        Unknown preset or field.
    """
    if name.startswith("file:"):
        base = load_preset_file(name[len("file:") :])
    else:
        try:
            base = PRESETS[name]
        except KeyError:
            raise PlantError(
                f"preset: expected one of {sorted(PRESETS)} or file:PATH, got {name!r}"
            ) from None
    unknown = sorted(set(overrides) - set(_WIRE_FIELDS))
    if unknown:
        hint = " (a RigParams field: use rig_preset)" if set(unknown) <= set(_RIG_FIELDS) else ""
        raise PlantError(f"preset({name!r}): unknown WireParams field(s) {unknown}{hint}")
    return replace(base, **_coerce(overrides, f"preset({name!r})"))


def rig_preset(name: str, **overrides: Any) -> RigParams:
    """Return the rig parameters that go with wire preset ``name`` (spring, pretension, sensors)."""
    try:
        base = RIG_PRESETS[name]
    except KeyError:
        raise PlantError(
            f"rig_preset: expected one of {sorted(RIG_PRESETS)}, got {name!r}"
        ) from None
    unknown = sorted(set(overrides) - set(_RIG_FIELDS))
    if unknown:
        raise PlantError(f"rig_preset({name!r}): unknown RigParams field(s) {unknown}")
    return replace(base, **overrides)


def wire_to_dict(wire: WireParams) -> dict[str, Any]:
    """Plain dict of a WireParams (lists for tuples), the form :func:`load_preset_file` reads."""
    d = dataclasses.asdict(wire)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


#: A decimal number with an optional exponent (what ``float`` reads, without nan/inf).
_PLAIN_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")


def load_preset_file(path: str | Path) -> WireParams:
    """Read a wire preset from YAML; keys are WireParams field names.

    The file may set ``base: sma1`` (a preset name) to start from; every other
    key overrides a field. Without ``base`` the WireParams defaults are used.
    A number written without a dot before its exponent (``5e-6``, which YAML
    reads as text) is read as the number.

    Raises
    ------
    PlantError
        Missing file, YAML that is not a mapping, unknown key or invalid value.
    """
    import yaml  # local import: only this loader needs YAML

    from smarig import yamlkeys

    path = Path(path)
    try:
        data = yamlkeys.load(path.read_text())
    except OSError as exc:
        raise PlantError(f"{path}: cannot read preset file: {exc}") from exc
    except yaml.YAMLError as exc:
        raise PlantError(yamlkeys.describe(exc, str(path), "not valid YAML: ")) from None
    if not isinstance(data, dict):
        raise PlantError(
            f"{path}: expected a mapping of WireParams fields, got {type(data).__name__}"
        )
    data = dict(data)
    base_name = data.pop("base", None)
    if base_name is not None and base_name not in PRESETS:
        raise PlantError(f"{path}: base: expected one of {sorted(PRESETS)}, got {base_name!r}")
    base = PRESETS[base_name] if base_name is not None else WireParams()
    unknown = sorted(set(data) - set(_WIRE_FIELDS))
    if unknown:
        raise PlantError(f"{path}: unknown WireParams field(s) {unknown}")
    for key, value in data.items():
        if key in ("name", "ms_poly", "increase_nt", "increase_j", "increase_drop_k"):
            continue
        if key in ("t_minor_s_c", "t_minor_f_c") and value is None:
            continue
        if isinstance(value, str) and _PLAIN_NUMBER.fullmatch(value.strip()):
            # YAML 1.1 reads 5e-6 (no dot) as text; an engineer wrote a number
            data[key] = value = float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise PlantError(f"{path}: {key}: expected a number, got {value!r}")
    try:
        return replace(base, **_coerce(data, str(path)))
    except PlantError as exc:
        raise PlantError(f"{path}: {exc}") from exc


__all__ = [
    "WireParams",
    "RigParams",
    "PRESETS",
    "RIG_PRESETS",
    "preset",
    "rig_preset",
    "load_preset_file",
    "wire_to_dict",
]
