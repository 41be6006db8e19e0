"""Synthetic runs of known wires for the fit tests (smarig.fit.synth: the sim's signal path in-process)."""

from __future__ import annotations

import pytest
from fitcases import CH6_PEAKS, CH6_SLOPE, sma1_truth

from smarig.fit.synth import binary_duty, synth_run, triangles_duration_s, triangles_duty
from smarig.plant import preset, rig_preset


@pytest.fixture(scope="session")
def binary_run(tmp_path_factory):
    """Make (or reuse) a synthetic binary run of the sma1 truth: heat_s at 5 V from t = 5 s."""
    cache: dict = {}

    def make(heat_s: float, duration_s: float = 150.0, seed: int = 1):
        key = (heat_s, duration_s, seed)
        if key not in cache:
            out = tmp_path_factory.mktemp(f"binary_{heat_s:g}s")
            cache[key] = synth_run(
                out / "run",
                sma1_truth(),
                rig_preset("sma1"),
                binary_duty(5.0, heat_s),
                duration_s,
                seed=seed,
                preset_name="sma1",
                mode="binary",
            )
        return cache[key]

    return make


@pytest.fixture(scope="session")
def ch6_profile_run(tmp_path_factory):
    """The chapter 6 decaying triangles on the ch6 truth (about 985 s)."""
    out = tmp_path_factory.mktemp("ch6_profile")
    dur = triangles_duration_s(CH6_PEAKS, CH6_SLOPE) + 5.0
    return synth_run(
        out / "run",
        preset("ch6"),
        rig_preset("ch6"),
        triangles_duty(CH6_PEAKS, CH6_SLOPE),
        dur,
        seed=7,
        preset_name="ch6",
        mode="profile",
    )
