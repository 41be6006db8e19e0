"""Emulation of the thesis's original sketch (docs/protocol.md, "Legacy firmware").

What the sketch does in one pass of its loop (``tests/legacy/sketch`` holds a
sketch written to behave the same way, built and run in simavr by the tests):

1. Read every byte waiting on the serial port into ``comdata``, with a
   ``delay(2)`` after each byte (a 7-byte command takes about 14 ms).
2. If bytes came, parse them as the sketch does (:func:`~smarig.protocol.legacy.sketch_parse`:
   every non-comma byte is a digit) into the three duties.
3. For each channel i: drive its pin high, add three readings of each of its
   taps (ADC channels i, i+3, i+6) to the tap accumulators, divide the
   accumulators by 3 (never cleared: a printed tap is (previous + three
   readings) / 3), ``analogWrite`` the duty.
4. Read the displacement (A15) and the load (A11), print
   ``x0,y0,z0,millis,disp,x1,y1,z1,x2,y2,z2,<comdata>,load``, clear
   ``comdata``, ``delay(10)``.

The two readings of where the ``while (Serial.available())`` body ends
(``sketch=`` in the URL): ``stream``, the pass runs forever and prints every
time; ``reply``, the whole pass sits inside the ``while``: silent until a
command comes, then one line per command. The timing constants below were
measured on tests/legacy/sketch in simavr (the pass lengths are in
docs/simulated-rig.md; tests/legacy compares).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

from smarig.protocol.legacy import LEGACY_CHANNELS, format_legacy_line, sketch_parse
from smarig.sim.firmware import US_PER_BYTE, PlantDriver, PlantLike

__all__ = ["LegacySketch", "SKETCH_READINGS"]

log = logging.getLogger(__name__)

SKETCH_READINGS = ("stream", "reply")
ADC_US = 112  # one analogRead: 13 ADC clocks at 125 kHz plus the call (simavr)
CHANNEL_US = 9 * ADC_US + 20  # one channel: pin high, nine readings, analogWrite
BYTE_DELAY_US = 2000  # delay(2) after each byte read
LOOP_DELAY_US = 10_000  # delay(10) at the end of a pass
TX_BUFFER = 64  # the Arduino core's serial transmit buffer, bytes
PRINT_US = 1850  # formatting and queueing the 13 printed fields, String handling
_IDLE_US = 1_000_000  # next_event_us when silent and nothing is coming


class LegacySketch(PlantDriver):
    """The thesis's sketch over a plant of 1..3 wires.

    Parameters
    ----------
    plant : PlantLike
    reading : ``"stream"`` or ``"reply"``
        Which reading of the sketch's silence behaviour (module docstring).
    channels : sequence of int or None
        The sketch channel (0..2) each plant wire is wired to; default wire k
        on channel k. Channels without a wire read 0 V on every tap.

    Attributes
    ----------
    now_us : int
        Device clock, µs since power-up.
    out : bytearray
        Bytes sent and not yet taken by the host.
    received : list of bytes
        Every ``comdata`` string the sketch parsed (for tests).
    """

    name = "legacy-sim"

    def __init__(
        self,
        plant: PlantLike,
        reading: str = "reply",
        channels: Sequence[int] | None = None,
    ) -> None:
        n = plant.n_wires
        if not 1 <= n <= LEGACY_CHANNELS:
            raise ValueError(f"the legacy sketch drives 1..{LEGACY_CHANNELS} wires, got {n}")
        if reading not in SKETCH_READINGS:
            raise ValueError(f"reading: expected one of {SKETCH_READINGS}, got {reading!r}")
        ch = list(range(n)) if channels is None else [int(c) for c in channels]
        if len(ch) != n or len(set(ch)) != n or not all(0 <= c < LEGACY_CHANNELS for c in ch):
            raise ValueError(
                f"channels: expected {n} distinct sketch channels in 0..2, one per wire, got {ch}"
            )
        self.plant = plant
        self.n_wires = n
        self.reading = reading
        self.wire_of = {c: k for k, c in enumerate(ch)}
        self.out = bytearray()
        self.received: list[bytes] = []
        self.now_us = 0
        self._plant_us = 0
        self._pulse_windows: list[tuple[int, int]] = []
        self.duties = [0] * n
        self.reset()

    def reset(self) -> None:
        """Board reset: duties 0, accumulators 0, ``millis()`` from 0 (the plant keeps its state)."""
        self._run_plant(self.now_us)
        self._clock0_us = self.now_us
        self.duties = [0] * self.n_wires
        self._levels = [0] * LEGACY_CHANNELS
        self._acc = [[0, 0, 0] for _ in range(LEGACY_CHANNELS)]
        self._rx: list[tuple[int, int]] = []  # (arrival µs, byte)
        self._pending: list[tuple[int, bytes]] = []  # (fully sent µs, line)
        self._tx_free_us = self.now_us
        self._next_loop_us: int | None = self.now_us if self.reading == "stream" else None

    # ------------------------------------------------------------------ time
    def _next_pass_us(self) -> int | None:
        if self.reading == "stream":
            return self._next_loop_us
        if not self._rx:
            return None
        free = self._next_loop_us if self._next_loop_us is not None else 0
        return max(free, self._rx[0][0])

    def next_event_us(self) -> int:
        """Device time (µs) of the next pass start or line fully transmitted."""
        cands = [t for t in (self._next_pass_us(),) if t is not None]
        if self._pending:
            cands.append(self._pending[0][0])
        return min(cands) if cands else self.now_us + _IDLE_US

    def run_until(self, t_us: int) -> None:
        """Advance the device to ``t_us``; lines fully transmitted by then go to :attr:`out`."""
        while True:
            start = self._next_pass_us()
            sent = self._pending[0][0] if self._pending else None
            if sent is not None and (start is None or sent <= start):
                if sent > t_us:
                    break
                self._run_plant(sent)
                self.now_us = max(self.now_us, sent)
                self.out += self._pending.pop(0)[1]
            elif start is not None and start <= t_us:
                self._run_plant(start)
                self.now_us = max(self.now_us, start)
                self._pass(start)
            else:
                break
        if t_us > self.now_us:
            self._run_plant(t_us)
            self.now_us = t_us

    # ------------------------------------------------------------------ the pass
    def _pass(self, start: int) -> None:
        t = start
        comdata = bytearray()
        rx = self._rx
        while rx and rx[0][0] <= t:
            comdata.append(rx.pop(0)[1])
            t += BYTE_DELAY_US
        if comdata:
            self.received.append(bytes(comdata))
            levels = sketch_parse(bytes(comdata))
            if levels is not None:
                self._levels = list(levels)
        self._run_plant(t)
        self.duties = [self._levels[c] for c in self.wire_of]
        self._pulse_windows = [(0, 0)] * self.n_wires
        printed = []
        for c in range(LEGACY_CHANNELS):
            k = self.wire_of.get(c)
            sums = self._tap_sums(k) if k is not None else (0, 0, 0)
            acc = self._acc[c]
            for j in range(3):
                acc[j] = (acc[j] + sums[j]) // 3
            printed.append(tuple(acc))
            if k is not None:
                self._pulse_windows[k] = (t, t + CHANNEL_US)
            t += CHANNEL_US
        plant = self.plant
        disp = plant.adc(plant.displacement_volts())
        load = plant.adc(plant.load_volts())
        t += 2 * ADC_US + PRINT_US
        millis = (t - self._clock0_us) // 1000
        line = format_legacy_line(printed, millis, disp, bytes(comdata), load)
        begin = max(t, self._tx_free_us)
        done = begin + round(len(line) * US_PER_BYTE)
        self._tx_free_us = done
        self._pending.append((done, line))
        # print() blocks while the line does not fit in the transmit buffer
        t = max(t, done - round(TX_BUFFER * US_PER_BYTE))
        self._next_loop_us = t + LOOP_DELAY_US

    def _tap_sums(self, k: int) -> tuple[int, int, int]:
        """Sum of three readings of wire k's taps with its pin high (counts)."""
        plant = self.plant
        adc = plant.adc
        s = [0, 0, 0]
        for _ in range(3):
            v = plant.taps_volts(k, True)
            for j in range(3):
                s[j] += adc(v[j])
        return s[0], s[1], s[2]

    def receive(self, data: bytes) -> None:
        """Host bytes; they arrive one per byte time from now, as on the wire."""
        t = max(self.now_us, self._rx[-1][0] if self._rx else 0)
        for b in bytes(data):
            t += round(US_PER_BYTE)
            self._rx.append((t, b))
        del self._rx[:-1024]
