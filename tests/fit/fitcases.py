"""Known wires and inputs shared by the fit tests (imported by conftest.py and the tests)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import yaml

from smarig.plant import preset

# The chapter 6 identification recipe, read from the file the lead maintains, so the fit's
# test inputs are the recipe's: six triangles 2.35 -> 1.47 V at 5.88e-3 V/s from 5 s, pulse off.
CH6_RECIPE = Path(__file__).resolve().parents[2] / "configs" / "profile_ch6.yaml"
_ch6 = yaml.safe_load(CH6_RECIPE.read_text())
_seg = _ch6["controller"]["segments"][0]
assert _seg["kind"] == "triangles" and float(_seg["trough"]) == 0.0, CH6_RECIPE
CH6_PEAKS = tuple(float(p) for p in _seg["peaks"])
CH6_SLOPE = float(_seg["slope_per_s"])
CH6_START_S = float(_ch6["controller"]["start_s"])
CH6_PULSE = bool(_ch6["rig"].get("pulse", True))
# The fast tests' shorter profile: the same slope, three of the peaks (a major loop, one
# loop near the top of the polynomial range, one near its bottom); about 1930 s.
CH6_SHORT_PEAKS = (CH6_PEAKS[0], CH6_PEAKS[3], CH6_PEAKS[5])


def sma1_truth():
    return preset("sma1")


def sma1_base():
    """sma1 with the parameters a fit frees moved off the truth (q + e = Ms kept as in the truth)."""
    t = sma1_truth()
    ms, q = t.ms_c - 2.0, t.q_c * 0.8
    return replace(
        t,
        h0_w_m2k=t.h0_w_m2k * 1.1,
        latent_heat_j_kg=t.latent_heat_j_kg * 0.85,
        as_c=t.as_c + 2.0,
        af_c=t.af_c - 2.0,
        ms_c=ms,
        mf_c=t.mf_c + 2.0,
        q_c=q,
        e_c=t.e_c + (ms - t.ms_c) - (q - t.q_c),
        stroke_m=t.stroke_m * 0.95,
        r_m_ohm=t.r_m_ohm + 0.005,
        r_a_ohm=t.r_a_ohm - 0.005,
    )


def ch6_base():
    """ch6 with every default-free parameter off the truth: h0 -9 %, transformation
    temperatures 1-2 K, stroke -5 %, MS_s / MS_f 2 K / 1 K, the increase-stage table points
    by -0.06..+0.06, q by +6.7 K (e follows, so q + e = Ms still)."""
    t = preset("ch6")
    q = -26.0
    return replace(
        t,
        h0_w_m2k=150.0,
        as_c=52.0,
        af_c=78.0,
        ms_c=29.0,
        mf_c=23.0,
        q_c=q,
        e_c=29.0 - q,
        ms_s_c=49.0,
        ms_f_c=30.0,
        increase_j=(0.0, 0.1, 0.25, 0.15, 0.0),
        stroke_m=t.stroke_m * 0.95,
    )
