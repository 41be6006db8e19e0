"""The node wire (sma1, sma2): structure, ends, lead heat, and the figures the issue asks for.

Runs are the noise-free kernel runs of smarig.plant.fastsim (the same plant as the Rig);
the sampled, noisy path is covered by test_calibration.py.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from smarig.analysis.cycle import cycle_figures
from smarig.plant import RIG_PRESETS, Rig, fastsim, preset

RIG = RIG_PRESETS["sma1"]


A, B = "sma1_nodes", "sma2_nodes"


def _binary(wire: str, heat_s: float, **kw):
    wires = [preset(A), preset(B)]
    r = fastsim.binary(wires, RIG, ("sma1", "sma2").index(wire), heat_s, **kw)
    return r, cycle_figures(r.t_s, r.disp_mm, 5.0, 5.0 + heat_s)


@pytest.fixture(scope="module")
def strokes():
    return {h: _binary("sma1", h)[1].max_disp_mm for h in (3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 8.0)}


def test_both_wires_share_the_material_and_the_air():
    a, b = preset(A), preset(B)
    for key in (
        "h0_w_m2k",
        "h_slope_w_m2k2",
        "alpha_m_per_k",
        "alpha_a_per_k",
        "latent_heat_j_kg",
        "conductivity_w_mk",
        "n_nodes",
        "density_kg_m3",
        "specific_heat_j_kgk",
        "end_frame_w_k",
        "lead_heat_fraction",
    ):
        assert getattr(a, key) == getattr(b, key), key
    # the same bare wire: the cold tap-to-tap resistances differ by their leads only
    assert (a.r_m_ohm - a.r_lead_ohm) == pytest.approx(b.r_m_ohm - b.r_lead_ohm, abs=0.02)


def test_heating_power_of_the_two_wires_differs_only_by_their_circuits():
    rig = Rig.from_presets([A, B], noise=False)
    p = rig.params
    powers = []
    for w in rig.wires:
        r = rig.truth().r_ohm[rig.wires.index(w)]
        i = p.supply_v / (r + p.r_shunt_ohm + p.r_ds_on_ohm)
        powers.append(i * i * (r - w.r_lead_ohm))
    assert powers[1] / powers[0] == pytest.approx(1.0, abs=0.10)


def test_stroke_grows_with_heating_time_and_never_falls(strokes):
    hs = sorted(strokes)
    d = np.diff([strokes[h] for h in hs])
    assert np.all(d > -0.005), strokes


def test_sma2_three_second_pulse_is_a_complete_major_loop():
    r, f = _binary("sma2", 3.0)
    off = int(round(8.0 / 0.05))
    # the middle has transformed; the nodes next to the ends lag (about 5 % of the wire)
    assert r.xi[off, 1] > 0.94
    assert f.max_disp_mm == pytest.approx(0.71, abs=0.03)
    _, f4 = _binary("sma2", 4.0)
    assert f4.max_disp_mm == pytest.approx(f.max_disp_mm, abs=0.02)


def _pulse_delay(name: str, pulse_s: float = 1.1e-3) -> float:
    # as `smarig run` with rig.pulse true (settled) and false (from ambient), one wire
    with_p = fastsim.binary([preset(name)], RIG, 0, 5.0, pulse_s=pulse_s)
    without = fastsim.binary([preset(name)], RIG, 0, 5.0, pulse_s=0.0, settle_s=0.0)
    f1 = cycle_figures(with_p.t_s, with_p.disp_mm, 5.0, 10.0)
    f0 = cycle_figures(without.t_s, without.disp_mm, 5.0, 10.0)
    return f1.mf_s - f0.mf_s


def test_measurement_pulse_delay_grows_faster_than_the_pulse():
    # The thesis's 3 s (1.5-5 s asked) is NOT reached with the firmware's 1.1 ms pulse:
    # 15.0 s, the price of its 36 s T_df (docs/simulator.md, "The measurement pulse":
    # the two cannot both hold for a wire cooled by free convection). Held as a band;
    # the mechanism: the idle wire sits nearer Mf the stronger the pulse, so half the
    # pulse gives well under half the delay (6.0 s) and a quarter 2.7 s.
    full, half, quarter = (_pulse_delay(A, p) for p in (1.1e-3, 0.55e-3, 0.275e-3))
    assert 12.0 <= full <= 18.0, full
    assert 0.3 * full <= half <= 0.5 * full, (full, half)
    assert 0.3 * half <= quarter <= 0.6 * half, (half, quarter)


def test_ends_take_the_lead_heat_and_the_wire_is_colder_near_them():
    rig = Rig.from_presets([A], noise=False)
    for _ in range(60):
        rig.step(0.05, [1.0])
    temps = rig.node_temperatures(0)
    e0, e1 = rig.end_temperatures(0)
    assert temps[0] < temps[len(temps) // 2] and temps[-1] < temps[len(temps) // 2]
    assert min(e0, e1) > preset(A).ambient_c + 0.5  # warmed by the lead heat and the wire
    cold = Rig([replace(preset(A), lead_heat_fraction=0.0)], RIG, noise=False)
    for _ in range(60):
        cold.step(0.05, [1.0])
    assert max(cold.end_temperatures(0)) < min(e0, e1)


def test_lumped_preset_is_one_node_without_ends():
    w = preset("lumped")
    assert w.n_nodes == 1 and w.end_heat_capacity_j_k == 0.0
    rig = Rig.from_presets(["lumped"], noise=False)
    rig.step(1.0, [1.0])
    assert rig.end_temperatures(0) == (w.ambient_c, w.ambient_c)


def test_node_shifts_are_a_zero_mean_uniform_spread_unrelated_to_position():
    from smarig.plant.kernel import node_shifts

    assert np.all(node_shifts(1, 5.0) == 0.0) and np.all(node_shifts(24, 0.0) == 0.0)
    for nn in (2, 7, 24, 25):
        d = node_shifts(nn, 4.0)
        grid = 4.0 * (-1.0 + (2.0 * np.arange(nn) + 1.0) / nn)
        assert np.allclose(np.sort(d), grid)  # every grid value once: mean 0, |d| < spread
        if nn >= 24:  # not ordered along the wire
            assert abs(np.corrcoef(np.arange(nn), d)[0, 1]) < 0.3


def test_a_node_with_a_higher_shift_transforms_later():
    """Mid-way through a heating, among the wire's interior nodes (clear of the ends) the
    fraction falls with the shift, and the nodes behind are the hotter (they have
    absorbed less latent heat)."""
    from smarig.plant.kernel import node_shifts

    # 24 equal nodes: 18 interior ones sample the spread finely (the shipped 12 graded
    # nodes have 6, whose fractions span 0.29)
    w = replace(preset(A), ttr_spread_k=8.0, n_nodes=24, node_grading=1.0)
    rig = Rig([w], RIG, noise=False)
    while rig.truth().xi[0] < 0.5:
        rig.step(0.05, [1.0])
    inner = slice(3, w.n_nodes - 3)
    xi = rig.node_fractions(0)[inner]
    d = node_shifts(w.n_nodes, w.ttr_spread_k, w.node_grading)[inner]
    t = rig.node_temperatures(0)[inner]
    assert np.ptp(xi) > 0.3  # 16 K of spread over a 30 K transformation
    assert np.corrcoef(d, xi)[0, 1] < -0.9
    assert np.corrcoef(d, t)[0, 1] > 0.5


def test_spread_lengthens_the_cooling_stroke():
    """The nodes with the lowest Mf finish last: T_df grows with the spread."""
    tdf = []
    for s in (0.0, 6.0):
        w = replace(preset(A), ttr_spread_k=s)
        r = fastsim.binary([w], RIG, 0, 5.0)
        tdf.append(cycle_figures(r.t_s, r.disp_mm, 5.0, 10.0).T_df_s)
    assert tdf[1] > tdf[0] + 3.0, tdf


# ---------------------------------------------------------------- the graded mesh
GRADED = {"n_nodes": 12, "node_grading": 1.5}
EQUAL24 = {"n_nodes": 24, "node_grading": 1.0}


def test_node_lengths_grow_geometrically_from_both_ends():
    from smarig.plant.kernel import node_lengths

    assert np.array_equal(node_lengths(24, 1.0), np.full(24, 1.0 / 24))
    for nn, g in ((12, 1.5), (11, 1.8), (2, 2.0)):
        f = node_lengths(nn, g)
        assert f.sum() == pytest.approx(1.0, abs=1e-15)
        assert np.allclose(f, f[::-1], rtol=1e-15)  # symmetric about the middle
        half = f[: (nn + 1) // 2]
        assert np.allclose(half[1:] / half[:-1], g)
    # 12 nodes graded 1.5 along 140 mm: 3.37 mm at the clamps (the ends' thermal length
    # is about 5.6 mm), 25.6 mm in the middle
    f = node_lengths(12, 1.5) * 140.0
    assert f[0] == pytest.approx(3.37, abs=0.01) and f[5] == pytest.approx(25.58, abs=0.01)


def test_graded_shifts_tile_the_uniform_spread_by_length():
    from smarig.plant.kernel import node_lengths, node_shifts

    for nn, g in ((12, 1.5), (11, 1.8), (24, 1.2)):
        f = node_lengths(nn, g)
        d = node_shifts(nn, 4.0, g)
        assert abs(float(np.sum(f * d))) < 1e-12  # zero mean by length
        # sorted by offset, each node's share of [-4, 4] is its share of the length and
        # its offset is the middle of that share: the length below any share boundary is
        # the uniform distribution's
        i = np.argsort(d)
        upper = -4.0 + 8.0 * np.cumsum(f[i])
        assert np.allclose(d[i], upper - 4.0 * f[i]) and upper[-1] == pytest.approx(4.0)
        # not ordered along the wire, nor by node length
        assert abs(np.corrcoef(np.arange(nn), d)[0, 1]) < 0.3
        assert abs(np.corrcoef(f, np.abs(d))[0, 1]) < 0.5
    # grading 1.0 is the equal nodes' formula to the last bit
    assert np.array_equal(node_shifts(24, 4.0, 1.0), node_shifts(24, 4.0))


def test_node_grading_is_checked():
    from smarig.errors import PlantError

    for bad in (0.9, 5.0, float("nan"), True):
        with pytest.raises(PlantError, match="node_grading"):
            replace(preset(A), node_grading=bad)


def test_graded_constants_follow_the_node_lengths():
    """Heat capacity, latent heat, surface, Joule share and the conductances of each node
    are its length's; their sums are the wire's."""
    from smarig.plant import kernel

    w = replace(preset(A), **GRADED)
    P, S, E, OUT = kernel.build([w], RIG)
    f = kernel.node_lengths(12, 1.5)
    s = S[0, :12]
    assert P[0, kernel.P_GRADED] == 1.0
    assert np.allclose(s[:, kernel.S_WK], f, rtol=1e-15)
    assert s[:, kernel.S_CAPK].sum() == pytest.approx(w.heat_capacity_j_k, rel=1e-14)
    assert s[:, kernel.S_LMK].sum() == pytest.approx(w.latent_heat_j_kg * w.mass_kg, rel=1e-14)
    assert s[:, kernel.S_AREAK].sum() == pytest.approx(w.surface_m2, rel=1e-14)
    ka = w.conductivity_w_mk * w.area_m2
    gap = 0.5 * (f[:-1] + f[1:]) * w.length_m  # node centre to node centre
    assert np.allclose(s[:-1, kernel.S_GR], ka / gap, rtol=1e-14) and s[-1, kernel.S_GR] == 0.0
    g_half = ka / (0.5 * f[0] * w.length_m)
    assert P[0, kernel.P_GE] == pytest.approx(1.0 / (1.0 / g_half + 1.0 / w.end_contact_w_k))
    # the uniform mesh keeps its scalars, bit for bit
    P1, S1, _, _ = kernel.build([replace(preset(A), **EQUAL24)], RIG)
    assert P1[0, kernel.P_GRADED] == 0.0
    assert np.all(S1[0, :24, kernel.S_CAPK] == P1[0, kernel.P_CAP])
    assert np.all(S1[0, :24, kernel.S_WK] == 1.0 / 24)


def test_a_barely_graded_wire_is_the_uniform_wire():
    """The graded code path (length weights) with a grading of 1 + 1e-9 gives the uniform
    path's numbers to 1e-6: the two paths are the same physics."""
    wires = [replace(preset(A), **EQUAL24), replace(preset(B), **EQUAL24)]
    near = [replace(w, node_grading=1.0 + 1e-9) for w in wires]
    a = fastsim.binary(wires, RIG, 0, 5.0, post_s=40.0)
    b = fastsim.binary(near, RIG, 0, 5.0, post_s=40.0)
    assert np.max(np.abs(a.disp_mm - b.disp_mm)) < 1e-6
    assert np.max(np.abs(a.r_ohm - b.r_ohm)) < 1e-6
    assert np.max(np.abs(a.temperature_c - b.temperature_c)) < 1e-5


@pytest.fixture(scope="module")
def converged():
    """SMA1's binary figures (maximum, T_cd) and SMA2's 3 s cycle on 12 graded nodes, 24 and
    48 equal nodes."""
    out = {}
    equal48 = {"n_nodes": 48, "node_grading": 1.0}
    for key, kw in (("graded", GRADED), ("24", EQUAL24), ("48", equal48)):
        wires = [replace(preset(A), **kw), replace(preset(B), **kw)]
        row = {}
        for h in (4.0, 6.0, 10.0):
            r = fastsim.binary(wires, RIG, 0, h, post_s=100.0)
            row[h] = cycle_figures(r.t_s, r.disp_mm, 5.0, 5.0 + h)
        r = fastsim.binary(wires, RIG, 1, 3.0, post_s=200.0)
        row["sma2"] = cycle_figures(r.t_s, r.disp_mm, 5.0, 8.0)
        out[key] = row
    return out


def test_twelve_graded_nodes_give_the_fine_wire(converged):
    """12 nodes graded 1.5 are as close to 48 equal nodes as the 24 equal nodes are, or
    closer (docs/simulator.md, Thermal: measured figures)."""
    g, u24, fine = converged["graded"], converged["24"], converged["48"]
    for h in (4.0, 6.0, 10.0):
        assert g[h].max_disp_mm == pytest.approx(fine[h].max_disp_mm, abs=0.008), h
        assert g[h].T_cd_s == pytest.approx(fine[h].T_cd_s, abs=0.4), h
    assert g["sma2"].max_disp_mm == pytest.approx(fine["sma2"].max_disp_mm, abs=0.008)
    assert g["sma2"].cycle_s == pytest.approx(fine["sma2"].cycle_s, abs=1.0)
    # the 24 equal nodes are further off in the long pulses' maxima (on the shipped presets
    # 0.004 and 0.013 mm at 6 and 10 s, the graded 0.001 and 0.002 mm; SMA2's cycle is
    # within 0.5 s on both meshes)
    for h in (6.0, 10.0):
        assert abs(g[h].max_disp_mm - fine[h].max_disp_mm) < abs(
            u24[h].max_disp_mm - fine[h].max_disp_mm), h
