"""The compiled board of the sweeps' fast path against the Python firmware emulation."""

from __future__ import annotations

import numpy as np
import pytest

from smarig.sim.fastboard import CompiledBoard, covers
from smarig.sim.firmware import PULSE_US, US_PER_BYTE
from smarig.sim.protocol_sim import Serial as SimSerial
from smarig.sim.protocol_sim import build_device
from smarig.sweep.fast import _FieldsBoard, _line_bytes


def _device(url):
    dev = build_device(SimSerial().from_url(url), firmware=_FieldsBoard)
    dev.run_until(dev._next_tick_us)  # the power-up frame, as the fast path
    return dev


def _python_frames(dev, schedule):
    """What the fast path did before the compiled board: one tick, then the answer
    arriving when the frame's line has been sent (None: no answer)."""
    out = []
    for duties in schedule:
        tick = dev._next_tick_us
        dev.run_until(tick)
        f = dev.last
        out.append(list(f))
        if duties is None:
            continue
        arrive = tick + dev.n_wires * PULSE_US + round(_line_bytes(f) * US_PER_BYTE)
        dev.run_until(arrive)
        dev._run_plant(arrive)
        if duties != dev.duties:
            dev.duties = list(duties)
        dev._wd_tripped = False
        dev._last_cmd_ms = dev.millis()
    return out


def _board_frames(board, schedule):
    out = []
    for duties in schedule:
        out.append(board.frame())
        if duties is not None:
            board.command(duties)
    return out


def _schedule(n, frames, seed=0):
    rng = np.random.default_rng(seed)
    sched, d = [], [0] * n
    for i in range(frames):
        if i % 37 == 0:
            d = [int(x) for x in rng.choice([0, 0, 40, 128, 255], n)]
        # a stretch without answers: the device watchdog zeroes the duties
        sched.append(None if 400 <= i < 420 else list(d))
    return sched


@pytest.mark.parametrize("url", [
    "sim://?seed=3&settle_s=20",
    "sim://?seed=5&wires=sma1,sma2,sma1&ambient=30&settle_s=0",
    "sim://?seed=1&noise=0&wires=sma2&rate=50&settle_s=5",
])  # fmt: skip
def test_fields_and_plant_are_the_emulations(url):
    a, b = _device(url), _device(url)
    assert covers(b)
    sched = _schedule(a.n_wires, 1200)
    want = _python_frames(a, sched)
    board = CompiledBoard(b)
    got = _board_frames(board, sched)
    assert got == want  # every field of every frame, watchdog trip included
    flags = np.array([f[2] for f in want])
    assert (flags & 1).any()  # the watchdog tripped (Flags.WATCHDOG) in the stretch
    board.sync()
    assert b.plant.truth() == a.plant.truth()
    assert (b.now_us, b.seq, b.duties, b._last_cmd_ms) == (a.now_us, a.seq, a.duties, a._last_cmd_ms)
    # the noise stream goes on where the emulation's does
    na, nb = a.plant._noise, b.plant._noise
    assert [na.draw() for _ in range(50)] == [nb.draw() for _ in range(50)]


def test_what_it_does_not_cover():
    assert not covers(_device("sim://?pulse=0&settle_s=0"))
    # three wires at 100 Hz: 3.3 ms of pulses and a line of up to ~6 ms do not fit in 10 ms
    assert not covers(_device("sim://?wires=sma1,sma2,sma1&rate=100&settle_s=0"))
    with pytest.raises(ValueError, match="pulse"):
        CompiledBoard(_device("sim://?pulse=0&settle_s=0"))
