"""The plant behind avrsim:// is integrated to convergence: the same heating
(5 s at full power, then the measurement pulses only) given to a lone plant in
1 ms steps ends in the same state, and so does stepping each pulse apart and
the rest of the period in one step (as the pure-Python emulator does): the
plant solves each step's latent-heat split, so how a sample is cut into steps
does not matter."""

from __future__ import annotations

import pytest
from fwsession import close, open_port

from smarig.plant import Rig
from smarig.protocol import SetDuties

pytestmark = pytest.mark.firmware

HEAT_ON_S, HEAT_OFF_S, END_S = 1.0, 6.0, 36.0
PULSE_S = 1.1e-3


def _reference(
    ticks_s: list[float], heat_on: float, heat_off: float, end: float, h: float
) -> float:
    """Lone plant: heating interval plus a 1.1 ms pulse at each tick, steps of ``h`` s."""
    rig = Rig.from_presets(["sma1"], ambient_c=24.0, seed=0, noise=False)
    pulses = iter(ticks_s)
    nxt = next(pulses)
    t = 0.0
    n = round(end / h)
    for _ in range(n):
        a, b = t, t + h
        on = max(0.0, min(b, heat_off) - max(a, heat_on))
        while nxt is not None and nxt < b:
            lo, hi = max(a, nxt), min(b, nxt + PULSE_S)
            if hi > lo:  # pulse time not already covered by the heating
                on += max(0.0, (hi - lo) - max(0.0, min(hi, heat_off) - max(lo, heat_on)))
            if nxt + PULSE_S <= b:
                nxt = next(pulses, None)
            else:
                break
        rig.step(h, [min(on / h, 1.0)])
        t = b
    return rig.truth().displacement_mm


def _split_reference(ticks_s: list[float], heat_on: float, heat_off: float, end: float) -> float:
    """Lone plant stepped as the emulator does: each pulse its own step, the rest
    of the sample period one step."""
    rig = Rig.from_presets(["sma1"], ambient_c=24.0, seed=0, noise=False)
    t = 0.0
    for tick in [*ticks_s, end]:
        if tick > t:
            on = max(0.0, min(tick, heat_off) - max(t, heat_on))
            rig.step(tick - t, [min(on / (tick - t), 1.0)])
        if tick >= end:
            break
        rig.step(PULSE_S, [1.0])
        t = tick + PULSE_S
    return rig.truth().displacement_mm


def test_cooling_matches_a_converged_reference():
    s = open_port("avrsim://?wires=sma1&ambient=24&noise=0&settle_s=0")  # cold, as the references
    try:
        sent = {}

        def each(f):
            t = s.port.device_time_s
            d = 255 if HEAT_ON_S <= t < HEAT_OFF_S else 0
            if d and "on" not in sent:
                sent["on"] = t
            if not d and "on" in sent and "off" not in sent:
                sent["off"] = t
            return SetDuties((d,))

        while s.port.device_time_s < END_S:
            s.run_frames(1, each=each)
        disp = s.port.plant.truth().displacement_mm
        end = s.port.device_time_s
        ticks = [f.t_ms / 1000 for f in s.frames]
    finally:
        close(s)
    byte_s = 10 / 115200
    on, off = sent["on"] + 9 * byte_s, sent["off"] + 9 * byte_s  # "D,255*XXXX\n" on the wire
    fine = _reference(ticks, on, off, end, 1e-3)
    split = _split_reference(ticks, on, off, end)
    print(
        f"avrsim {disp:.4f} mm, 1 ms reference {fine:.4f} mm, split-step reference {split:.4f} mm"
    )
    assert disp == pytest.approx(fine, abs=0.02)
    assert split == pytest.approx(fine, abs=0.005)  # cutting the sample differently changes nothing
