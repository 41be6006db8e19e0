"""Known wires and inputs shared by the fit tests (imported by conftest.py and the tests)."""

from __future__ import annotations

from dataclasses import replace

from smarig.plant import preset

CH6_PEAKS = (2.35, 2.174, 1.998, 1.822, 1.646, 1.47)
CH6_SLOPE = 0.0235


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
