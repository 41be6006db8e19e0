"""Synthetic runs of known wires for the fit tests (smarig.fit.synth: the sim's signal path in-process)."""

from __future__ import annotations

import pytest
from fitcases import CH6_PEAKS, CH6_PULSE, CH6_SHORT_PEAKS, CH6_SLOPE, CH6_START_S, sma1_truth

from smarig.fit.data import DEFAULT_PULSE_US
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


def _ch6_run(out, peaks, seed):
    dur = triangles_duration_s(peaks, CH6_SLOPE, start_s=CH6_START_S) + 5.0
    return synth_run(
        out / "run",
        preset("ch6"),
        rig_preset("ch6"),
        triangles_duty(peaks, CH6_SLOPE, start_s=CH6_START_S),
        dur,
        seed=seed,
        pulse_us=DEFAULT_PULSE_US if CH6_PULSE else 0.0,
        preset_name="ch6",
        mode="profile",
    )


@pytest.fixture(scope="session")
def ch6_profile_run(tmp_path_factory):
    """configs/profile_ch6.yaml on the ch6 truth: six triangles, about 3910 s, pulse off."""
    return _ch6_run(tmp_path_factory.mktemp("ch6_profile"), CH6_PEAKS, 7)


@pytest.fixture(scope="session")
def ch6_short_run(tmp_path_factory):
    """Three of the recipe's triangles (2.35, 1.822, 1.47 V) at its slope, pulse off: 1930 s."""
    return _ch6_run(tmp_path_factory.mktemp("ch6_short"), CH6_SHORT_PEAKS, 5)
