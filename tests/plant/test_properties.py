"""Properties over random duty sequences (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smarig.plant import PRESETS, Rig, RigParams

NAMES = ("sma1_nodes", "ch6")  # the node wire (nodes, ends) and the chapter 6 minor loops


def max_slope(name: str) -> float:
    """Largest |dxi/dT| any branch of the model can have, 1/K."""
    w = PRESETS[name]
    slopes = [math.pi / 2 / (w.af_c - w.as_c), math.pi / 2 / (w.ms_c - w.mf_c)]
    for j0, j1, d0, d1 in zip(
        w.increase_j, w.increase_j[1:], w.increase_drop_k, w.increase_drop_k[1:], strict=False
    ):
        for a in np.linspace(0.0, 1.0, 101):
            j, d = j0 + a * (j1 - j0), d0 + a * (d1 - d0)
            if d > 0:
                slopes.append(j / d)
    return max(slopes)


# Duty segments: (duty for each wire, how many 50 ms samples it lasts).
segments = st.lists(
    st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.integers(1, 80)),
    min_size=1,
    max_size=25,
)
dts = st.sampled_from([0.001, 0.01, 0.05, 0.2])


def drive(rig: Rig, segs, dt: float):
    """Step ``rig`` through ``segs``; states recorded after every internal step.

    A step longer than the plant's internal step is integrated in several, and a node's
    temperature can turn inside it (cool, then warm): its fraction then moves with the
    path, not with the net change. So a step of ``dt`` is made as the ``m`` calls of
    ``dt / m`` the kernel would make of it, and each is recorded.
    """
    sub = rig.params.max_substep_s
    m = max(1, math.ceil(dt / sub - 1e-9))
    states = [rig.truth()]
    nodes = [_nodes(rig)]
    for d0, d1, n in segs:
        for _ in range(n * m):
            rig.step(dt / m, [d0, d1])
            states.append(rig.truth())
            nodes.append(_nodes(rig))
    drive.nodes = nodes  # type: ignore[attr-defined]
    return states


def _nodes(rig: Rig):
    return [(rig.node_temperatures(k), rig.node_fractions(k)) for k in range(rig.n_wires)]


@settings(max_examples=40, deadline=None)
@given(segs=segments, dt=dts)
def test_fraction_bounded_continuous_and_temperature_above_ambient(segs, dt):
    rig = Rig([PRESETS[n] for n in NAMES], RigParams(), noise=False)
    states = drive(rig, segs, dt)
    k_max = [max_slope(n) for n in NAMES]
    nodes = drive.nodes  # type: ignore[attr-defined]
    for i, (_a, b) in enumerate(zip(states, states[1:], strict=False)):
        for k, name in enumerate(NAMES):
            assert 0.0 <= b.xi[k] <= 1.0
            (ta, xa), (tb, xb) = nodes[i][k], nodes[i + 1][k]
            # no jumps, node by node: each node's fraction moves at most as fast as the
            # steepest branch allows for its own temperature change
            assert np.all(np.abs(xb - xa) <= k_max[k] * np.abs(tb - ta) + 1e-9)
            assert np.all((xb >= 0.0) & (xb <= 1.0))
            assert np.all(tb >= PRESETS[name].ambient_c - 1e-9)
            assert math.isfinite(b.r_ohm[k]) and 1.0 <= b.r_ohm[k] <= 1.7
        assert math.isfinite(b.displacement_mm) and -0.5 < b.displacement_mm < 2.5


@settings(max_examples=25, deadline=None)
@given(segs=segments, seed=st.integers(0, 2**31 - 1))
def test_same_seed_same_output(segs, seed):
    def record(s: int):
        rig = Rig.from_presets(["sma1", "sma2"], seed=s, noise=True)
        out = []
        for d0, d1, n in segs:
            for _ in range(n):
                rig.step(0.05, [d0, d1])
                out.append(
                    (
                        rig.taps_volts(0, True),
                        rig.taps_volts(1, d1 > 0.5),
                        rig.displacement_volts(),
                        rig.load_volts(),
                    )
                )
        return out

    assert record(seed) == record(seed)


@settings(max_examples=20, deadline=None)
@given(segs=segments)
def test_sensor_noise_stays_small(segs):
    # Noise is a sensor property: the noisy laser reading stays within a few noise sigmas
    # of the noise-free one, and the plant state is the same with and without noise.
    noisy = Rig.from_presets(["sma1", "sma2"], seed=3, noise=True)
    quiet = Rig.from_presets(["sma1", "sma2"], noise=False)
    s = noisy.params.laser_noise_v
    for d0, d1, n in segs:
        for _ in range(n):
            noisy.step(0.05, [d0, d1])
            quiet.step(0.05, [d0, d1])
        assert abs(noisy.displacement_volts() - quiet.displacement_volts()) < 6 * s
        assert noisy.truth() == quiet.truth()
