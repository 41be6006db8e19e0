"""Emulation of the thesis's original sketch (docs/protocol.md, "Legacy firmware").

Its loop, as the digest describes it: take the latest host line ``p1,p2,p3``
(three duties), then for each of its three channels drive the pin fully on,
read the three taps three times each (rounded mean), switch it back to the
commanded PWM; print ``x0,y0,z0,millis,disp,x1,y1,z1,x2,y2,z2,echo,load``
(``echo`` = p1, ``millis`` taken after the readings); ``delay(10)``. No
checksum, hello, watchdog or fixed clock: one loop lasts ``loop_ms`` (40 ms by
default) plus a seeded jitter of up to ±1 ms. Channels without a wire print
``0,0,0``. Malformed host lines are ignored, as the sketch's parser would.
"""

from __future__ import annotations

import logging
import random

from smarig.errors import ProtocolError
from smarig.protocol.legacy import LEGACY_CHANNELS, format_legacy_line, parse_legacy_command
from smarig.sim.firmware import PULSE_US, US_PER_BYTE, PlantDriver, PlantLike, _adc_gain

__all__ = ["LegacySketch"]

log = logging.getLogger(__name__)


class LegacySketch(PlantDriver):
    """The 13-field sketch over a plant of 1..3 wires (channel K is wire K+1).

    Parameters
    ----------
    plant : PlantLike
    seed : int
        Seed of the loop-time jitter.
    loop_ms : float, ms
        Mean loop period.

    Attributes
    ----------
    now_us : int
        Device clock, µs since power-up.
    out : bytearray
        Bytes sent and not yet taken by the host.
    """

    name = "legacy-sim"

    def __init__(self, plant: PlantLike, seed: int = 0, loop_ms: float = 40.0) -> None:
        n = plant.n_wires
        if not 1 <= n <= LEGACY_CHANNELS:
            raise ValueError(f"the legacy sketch drives 1..{LEGACY_CHANNELS} wires, got {n}")
        self.plant = plant
        self._gain = _adc_gain(plant)
        self.n_wires = n
        self.out = bytearray()
        self._rng = random.Random(seed)
        self._loop_us = int(loop_ms * 1000)
        self.now_us = 0
        self._plant_us = 0
        self._pulse_windows: list[tuple[int, int]] = []
        self.duties = [0] * n
        self.reset()

    def reset(self) -> None:
        """Board reset: duties 0, ``millis()`` from 0 again (the plant keeps its state)."""
        self._run_plant(self.now_us)
        self._clock0_us = self.now_us
        self.duties = [0] * self.n_wires
        self._echo = 0
        self._rx = b""
        self._next_loop_us = self.now_us
        self._pending: tuple[int, bytes] | None = None

    def next_event_us(self) -> int:
        """Device time (µs) of the next loop start or line fully transmitted."""
        if self._pending is not None and self._pending[0] <= self._next_loop_us:
            return self._pending[0]
        return self._next_loop_us

    def run_until(self, t_us: int) -> None:
        """Advance the device to ``t_us``; lines fully transmitted by then go to :attr:`out`."""
        while True:
            pending = self._pending
            start = self._next_loop_us
            if pending is not None and pending[0] <= start:
                if pending[0] > t_us:
                    break
                self._run_plant(pending[0])
                self.now_us = pending[0]
                self.out += pending[1]
                self._pending = None
            else:
                if start > t_us:
                    break
                self._run_plant(start)
                self.now_us = start
                self._loop(start)
        if t_us > self.now_us:
            self.now_us = t_us

    def _loop(self, start: int) -> None:
        self._apply_latest_line()
        self._pulse_windows = [
            (start + j * PULSE_US, start + (j + 1) * PULSE_US) for j in range(self.n_wires)
        ]
        taps = [self._read_taps(k, True) for k in range(self.n_wires)]
        plant = self.plant
        disp = plant.adc(plant.displacement_volts())
        load = plant.adc(plant.load_volts())
        done = start + LEGACY_CHANNELS * PULSE_US
        millis = (done - self._clock0_us) // 1000
        line = format_legacy_line(taps, millis, disp, self._echo, load)
        self._pending = (done + round(len(line) * US_PER_BYTE), line)
        jitter = self._rng.randint(-1000, 1000)
        self._next_loop_us = start + self._loop_us + jitter

    def _apply_latest_line(self) -> None:
        if b"\n" not in self._rx:
            return
        *lines, self._rx = self._rx.split(b"\n")
        for line in reversed(lines):
            try:
                d = parse_legacy_command(line)
            except ProtocolError:
                log.debug("legacy sketch ignores host line %r", line[:40])
                continue
            self._run_plant(self.now_us)
            self.duties = list(d[: self.n_wires])
            self._echo = d[0]
            return

    def receive(self, data: bytes) -> None:
        """Bytes from the host; the sketch reads them at its next loop start."""
        self._rx = (self._rx + bytes(data))[-1024:]
