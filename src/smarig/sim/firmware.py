"""Emulation of the smarig firmware (docs/protocol.md v1), driving a plant model.

Pure and deterministic: a device clock in integer microseconds, no I/O, no
wall clock. The pyserial handler (:mod:`smarig.sim.protocol_sim`)
decides when device time advances (virtual or paced to the wall clock).

Timing model of one sample tick at device time ``T`` (µs):

1. the plant runs up to ``T`` with the duties in effect (each duty changes at
   the device time its ``D`` command arrived);
2. watchdog check: no valid command for ``watchdog_ms`` (reference: power-up
   or the last valid command) zeroes every duty and sets ``WATCHDOG``;
3. taps: wire by wire, with the pulse on, the MOSFET is driven fully on for
   ``pulse_us`` (1100 µs) and each tap is the rounded mean of 3 conversions
   read with the MOSFET on; the pulse's extra on-time is folded into the duty
   passed to the plant. With the pulse off, each wire's taps are read with
   the MOSFET on with probability ``duty / 255`` (the PWM phase the tick falls
   on; seeded);
4. the frame (``t_ms = T // 1000``, duties in effect) is complete after the
   sampling (``n_wires * pulse_us``) and goes into the UART transmit queue
   (256 bytes, as the firmware's Makefile sets); the UART sends 86.8 µs per
   byte (115200 baud, 8N1), so a line reaches the host when its last byte is
   sent. A line that does not fit in the free queue sets ``OVERRUN`` in the
   next frame (it is still sent whole, as ``Serial.write`` blocks).

Commands are executed at the device time they arrive (:meth:`SmarigFirmware.receive`);
their answers (``A``, ``E``, ``H`` lines) are queued at once, and a ``D``
changes the duty from that instant.
"""

from __future__ import annotations

import collections
import logging
import random
from binascii import crc_hqx
from collections.abc import Sequence
from typing import Protocol

from smarig import __version__
from smarig.plant.sensors import tap_counts
from smarig.protocol.commands import (
    CommandRejected,
    HelloRequest,
    SetDuties,
    SetPulse,
    SetRate,
    SetWatchdog,
    Stop,
    parse_command,
)
from smarig.protocol.lines import (
    MAX_HOST_LINE,
    PROTOCOL_VERSION,
    Ack,
    DeviceReportedError,
    ErrorCode,
    format_ack,
    format_error,
    format_hello,
)
from smarig.types import PWM_MAX, Flags, Hello

__all__ = [
    "MAX_WIRES",
    "PULSE_US",
    "TX_QUEUE_BYTES",
    "US_PER_BYTE",
    "PlantDriver",
    "PlantLike",
    "SmarigFirmware",
    "pin_map",
]

log = logging.getLogger(__name__)

MAX_WIRES = 3  # as firmware/arduino_mega (SMARIG_N_WIRES 1..3)
PWM_PINS = (11, 12, 13)  # OC1A, OC1B, OC1C
TAP_PINS = (("A0", "A1", "A2"), ("A3", "A4", "A5"), ("A8", "A9", "A10"))
US_PER_BYTE = 10 * 1_000_000 / 115200  # 8N1 at 115200 baud, µs per byte
TX_QUEUE_BYTES = 256  # the firmware's SERIAL_TX_BUFFER_SIZE
PULSE_US = 1100  # measurement pulse per wire (docs/protocol.md)
DEFAULT_WATCHDOG_MS = 300
_WATCHDOG, _PULSE, _BOOT = int(Flags.WATCHDOG), int(Flags.PULSE), int(Flags.BOOT)
_CMD_ERROR, _OVERRUN = int(Flags.CMD_ERROR), int(Flags.OVERRUN)


class PlantLike(Protocol):
    """What the emulated firmware and the simavr harness (:mod:`smarig.avrsim.loop`) need from
    a plant (:class:`smarig.plant.Rig` has it)."""

    @property
    def n_wires(self) -> int: ...

    def step(self, dt_s: float, duties: Sequence[float]) -> None: ...

    def taps_volts(self, k: int, mosfet_on: bool) -> tuple[float, float, float]: ...

    def displacement_volts(self) -> float: ...

    def load_volts(self) -> float: ...

    def adc(self, volts: float) -> int: ...


def _adc_gain(plant: PlantLike) -> tuple[int, float] | None:
    """(full-scale count, reference V) of a :class:`smarig.plant.Rig`, or None for other plants."""
    params = getattr(plant, "params", None)
    if params is None:
        return None
    try:
        return int(params.adc_max_count), float(params.adc_vref_v)
    except AttributeError:
        return None


def pin_map(n_wires: int) -> dict[str, str]:
    """The Mega pin map of an ``n_wires`` rig, as the hello reply lists it (as the firmware)."""
    return {
        "pwm": ":".join(str(p) for p in PWM_PINS[:n_wires]),
        "taps": ":".join(pin for tap in TAP_PINS[:n_wires] for pin in tap),
        "disp": "A6",
        "load": "A7",
    }


class PlantDriver:
    """Steps a plant piecewise with PWM duties (0..255) and measurement-pulse windows.

    Attributes
    ----------
    duties : list of int
        PWM duty per wire in effect now, 0..255.
    """

    plant: PlantLike
    duties: list[int]
    _gain: tuple[int, float] | None = None
    _plant_us: int
    _pulse_windows: list[tuple[int, int]]

    def _run_plant(self, t_us: int) -> None:
        """Step the plant from its time to ``t_us`` with the duties in effect plus pulse on-time.

        A pulse window ``[a, b)`` of wire j (MOSFET fully on) overlapping the
        step adds its on-time to wire j's mean on-fraction over the step.
        """
        p = self._plant_us
        if t_us <= p:
            return
        span = t_us - p
        duties = [d / PWM_MAX for d in self.duties]
        for j, (a, b) in enumerate(self._pulse_windows):
            lo = a if a > p else p
            hi = b if b < t_us else t_us
            if hi > lo:
                d = duties[j]
                # at most 1: d + (1 - d) rounds to 1 + 2**-52 for some counts (115 of 255)
                duties[j] = min(1.0, d + (1.0 - d) * (hi - lo) / span)
        self.plant.step(span * 1e-6, duties)
        self._plant_us = t_us

    def _read_taps(self, k: int, on: bool) -> tuple[int, int, int]:
        """Wire k's taps, each the rounded mean of 3 conversions (counts)."""
        plant = self.plant
        gain = self._gain
        if gain is None:
            return tap_counts(plant, k, on)
        taps = plant.taps_volts
        a = taps(k, on)
        b = taps(k, on)
        c = taps(k, on)
        top, vref = gain
        out = []
        for x, y, z in zip(a, b, c, strict=True):
            # smarig.plant.sensors.tap_counts with adc_count's rounding and clipping,
            # inlined for speed (a Rig's ADC gain read once)
            s = 0
            for v in (x, y, z):
                n = round(v * top / vref)
                s += 0 if n < 0 else (top if n > top else n)
            out.append((s + 1) // 3)
        return out[0], out[1], out[2]


class SmarigFirmware(PlantDriver):
    """The smarig firmware of docs/protocol.md, emulated over a plant.

    Parameters
    ----------
    plant : PlantLike
        The rig model (``n_wires`` 1..``MAX_WIRES``).
    rate_hz : int
        Power-up sample rate, 10..100 Hz (the real firmware powers up at 20).
    pulse : bool
        Measurement pulse at power-up.
    seed : int
        Seed of the PWM-phase draws used when the pulse is off.
    watchdog_ms : int
        Power-up watchdog timeout, ms.

    Attributes
    ----------
    now_us : int
        Device clock, µs since power-up.
    out : bytearray
        Bytes sent by the device and not yet taken by the host (the handler
        drains it).
    """

    name = "smarig-sim"

    def __init__(
        self,
        plant: PlantLike,
        rate_hz: int = 20,
        pulse: bool = True,
        seed: int = 0,
        watchdog_ms: int = DEFAULT_WATCHDOG_MS,
    ) -> None:
        n = plant.n_wires
        if not 1 <= n <= MAX_WIRES:
            raise ValueError(f"the emulated Mega drives 1..{MAX_WIRES} wires, got {n}")
        if not 10 <= rate_hz <= 100:
            raise ValueError(f"rate_hz: expected 10..100, got {rate_hz}")
        self.plant = plant
        self._gain = _adc_gain(plant)
        self.n_wires = n
        self.out = bytearray()
        self._rng = random.Random(seed)
        self._boot_rate = rate_hz
        self._boot_pulse = pulse
        self._boot_watchdog = watchdog_ms
        self.now_us = 0
        self._plant_us = 0
        self.reset()

    # ---------------------------------------------------------------- state

    def reset(self) -> None:
        """Board reset: power-up state, ``seq`` 0 and ``BOOT`` on the next frame.

        The plant keeps its state (a reset does not cool the wires); the
        device clock restarts at 0 only in the frames (``t_ms``), while
        :attr:`now_us` keeps counting for the handler.
        """
        self._run_plant(self.now_us)
        self._clock0_us = self.now_us
        self.duties = [0] * self.n_wires
        self.rate_hz = self._boot_rate
        self.period_us = round(1_000_000 / self.rate_hz)
        self.watchdog_ms = self._boot_watchdog
        self.pulse = self._boot_pulse
        self.seq = 0
        self._flags = 0  # plain int: IntFlag arithmetic costs ~1 µs per operation
        self._wd_tripped = False
        self._last_cmd_ms = 0
        self._next_tick_us = self.now_us  # first frame at power-up
        self._last_tick_us = self.now_us
        self._pulse_windows: list[tuple[int, int]] = []
        self._rx = b""
        self._rx_discarding = False
        self._txq: collections.deque[tuple[int, bytes]] = collections.deque()
        self._uart_free_us = self.now_us  # when the UART has sent every queued byte

    def millis(self) -> int:
        """The device's ``millis()`` now."""
        return (self.now_us - self._clock0_us) // 1000

    def hello(self) -> Hello:
        """The current hello reply."""
        return Hello(
            self.name,
            __version__,
            PROTOCOL_VERSION,
            self.n_wires,
            self.rate_hz,
            self.watchdog_ms,
            self.pulse,
            PULSE_US,
            pin_map(self.n_wires),
        )

    # ----------------------------------------------------------------- time

    @property
    def uart_idle_us(self) -> int:
        """Device time (µs) at which every queued line has been sent."""
        return self._uart_free_us

    def next_event_us(self) -> int:
        """Device time (µs) of the next event: a sample tick or a line fully transmitted."""
        txq = self._txq
        if txq and txq[0][0] <= self._next_tick_us:
            return txq[0][0]
        return self._next_tick_us

    def run_until(self, t_us: int) -> None:
        """Advance the device to ``t_us``: every tick and line due by then happens.

        Lines fully transmitted by ``t_us`` are appended to :attr:`out`.
        """
        txq = self._txq
        while True:
            tick = self._next_tick_us
            if txq and txq[0][0] <= tick:
                avail = txq[0][0]
                if avail > t_us:
                    break
                self._run_plant(avail)
                self.now_us = avail
                self.out += txq.popleft()[1]
            else:
                if tick > t_us:
                    break
                self._run_plant(tick)
                self.now_us = tick
                self._tick(tick)
        if t_us > self.now_us:
            self.now_us = t_us

    def _send(self, line: bytes, ready_us: int) -> None:
        """Queue ``line`` for the UART at ``ready_us``; it reaches the host when fully sent."""
        start = ready_us if ready_us > self._uart_free_us else self._uart_free_us
        queued = (start - ready_us) / US_PER_BYTE  # bytes still waiting in the queue
        if queued + len(line) > TX_QUEUE_BYTES:
            self._flags |= _OVERRUN
        done = start + round(len(line) * US_PER_BYTE)
        self._uart_free_us = done
        self._txq.append((done, line))

    def _tick(self, tick: int) -> None:
        """The sample tick at ``tick`` µs: watchdog, taps, frame scheduled for transmission."""
        fields = self._sample(tick)
        body = b"F," + b",".join(b"%d" % v for v in fields)
        line = b"%s*%04X\r\n" % (body, crc_hqx(body, 0))
        self._send(line, tick + self.n_wires * PULSE_US)

    def _sample(self, tick: int) -> list[int]:
        """The tick's frame fields (``seq, t_ms, flags, taps..., disp, load, duties...``).

        Watchdog, measurement-pulse windows and the taps' conversions happen
        here; :meth:`_tick` formats and queues the line (the in-process fast
        path of the sweeps takes the fields as they are).
        """
        self._last_tick_us = tick
        self._next_tick_us = tick + self.period_us
        t_ms = (tick - self._clock0_us) // 1000
        flags = self._flags | (_BOOT if self.seq == 0 else 0)
        if not self._wd_tripped and t_ms - self._last_cmd_ms >= self.watchdog_ms:
            self._wd_tripped = True
            self.duties = [0] * self.n_wires
            log.info("watchdog tripped at t=%d ms (last command at %d ms)", t_ms, self._last_cmd_ms)
        if self._wd_tripped:
            flags |= _WATCHDOG
        plant = self.plant
        adc = plant.adc
        fields = [self.seq, t_ms % 2**32, 0]
        n = self.n_wires
        pulse = self.pulse
        if pulse:
            flags |= _PULSE
            self._pulse_windows = [
                (tick + j * PULSE_US, tick + (j + 1) * PULSE_US) for j in range(n)
            ]
        else:
            self._pulse_windows = []
        rnd = self._rng.random
        for k in range(n):
            if pulse:
                on = True
            else:
                d = self.duties[k]
                on = d >= PWM_MAX or (d > 0 and rnd() * PWM_MAX < d)
            fields.extend(self._read_taps(k, on))
        fields.append(adc(plant.displacement_volts()))
        fields.append(adc(plant.load_volts()))
        fields.extend(self.duties)
        fields[2] = flags
        self.seq += 1
        self._flags = 0
        return fields

    # ------------------------------------------------------------- commands

    def receive(self, data: bytes) -> None:
        """Bytes from the host, arriving at :attr:`now_us`; executes every complete line.

        As the firmware: up to 65 bytes are kept (64 and a ``\\r``); the rest
        of a longer line is dropped and ``E,LONG`` answered at its newline.
        """
        buf = self._rx + data if self._rx else bytes(data)
        keep = MAX_HOST_LINE + 1
        while True:
            i = buf.find(b"\n")
            if i < 0:
                break
            line = buf[:i]
            buf = buf[i + 1 :]
            if self._rx_discarding or len(line) > keep:
                self._rx_discarding = False
                self._reject(CommandRejected(ErrorCode.LONG, f"line over {MAX_HOST_LINE} bytes"))
            else:
                self._line(line)
        if len(buf) > keep:
            self._rx_discarding = True
            buf = b""
        self._rx = buf

    def _line(self, line: bytes) -> None:
        if line[-1:] == b"\r":
            line = line[:-1]
        if not line:
            return  # a bare newline is not a command
        try:
            cmd = parse_command(line, self.n_wires)
        except CommandRejected as exc:
            self._reject(exc)
            return
        self._last_cmd_ms = self.millis()
        if isinstance(cmd, SetDuties):
            duties = list(cmd.duties)
            if duties != self.duties:
                self._run_plant(self.now_us)  # the old duties up to now
                self.duties = duties
            self._wd_tripped = False
        elif isinstance(cmd, SetRate):
            self.rate_hz = cmd.hz
            self.period_us = round(1_000_000 / cmd.hz)
            self._reschedule()
            self._reply(format_ack(Ack("R", cmd.hz)))
        elif isinstance(cmd, SetWatchdog):
            self.watchdog_ms = cmd.ms
            self._reply(format_ack(Ack("W", cmd.ms)))
        elif isinstance(cmd, SetPulse):
            self.pulse = cmd.on
            self._reply(format_ack(Ack("P", int(cmd.on))))
        elif isinstance(cmd, Stop):
            self._run_plant(self.now_us)
            self.duties = [0] * self.n_wires
            self._reply(format_ack(Ack("S")))
        elif isinstance(cmd, HelloRequest):
            self._reply(format_hello(self.hello()))

    def _reschedule(self) -> None:
        """After ``R``: the next tick comes one new period after the last one (or now)."""
        self._next_tick_us = max(self._last_tick_us + self.period_us, self.now_us)

    def _reply(self, line: bytes) -> None:
        self._send(line, self.now_us)

    def _reject(self, exc: CommandRejected) -> None:
        log.debug("command rejected: %s", exc)
        self._flags |= _CMD_ERROR
        self._reply(format_error(DeviceReportedError(exc.code, exc.detail)))
