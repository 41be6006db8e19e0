"""A simulated ATmega2560 running a firmware ELF (ctypes over the C harness).

:class:`AvrMachine` knows the pin maps (the smarig firmware's, the thesis
sketch's, or an explicit one: docs/firmware.md) but nothing of
the plant: it runs cycles, exchanges UART0 bytes, takes voltage tables for the
ADC and reports every wire's MOSFET on-time. :class:`smarig.sim.avr.loop.FirmwareInTheLoop`
couples it to the plant model.
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

from smarig.sim.avr._lib import AvrSimError, load_library

log = logging.getLogger(__name__)

F_CPU = 16_000_000  # Hz, the Mega's crystal
N_CHANNELS = 16
RING = 3  # noisy values per tap channel and MOSFET state, one per conversion


@dataclass(frozen=True)
class WirePins:
    """Where the harness looks for one wire's MOSFET drive and taps.

    Attributes
    ----------
    pwm_pin : int
        Arduino pin number (documentation only).
    tccra, ocr, port, ddr : int
        Data-space addresses of the timer control register A, the compare
        register's low byte, PORTx and DDRx.
    com_bit : int
        Bit of TCCRnA that connects the timer output (COMnx1).
    bit : int
        Pin bit in PORTx/DDRx.
    taps : tuple of int
        ADC channels of v1, v2, v3.
    """

    pwm_pin: int
    tccra: int
    ocr: int
    port: int
    ddr: int
    com_bit: int
    bit: int
    taps: tuple[int, int, int]


# Timer1 (TCCR1A 0x80), OCR1AL/BL/CL 0x88/0x8A/0x8C, PORTB 0x25, DDRB 0x24.
MEGA_WIRES: tuple[WirePins, ...] = (
    WirePins(11, 0x80, 0x88, 0x25, 0x24, 7, 5, (0, 1, 2)),
    WirePins(12, 0x80, 0x8A, 0x25, 0x24, 5, 6, (3, 4, 5)),
    WirePins(13, 0x80, 0x8C, 0x25, 0x24, 3, 7, (8, 9, 10)),
)
DISP_CHANNEL = 6
LOAD_CHANNEL = 7

# Arduino Mega 2560 PWM pins as analogWrite drives them (the core's timer map):
# pin -> (TCCRnA, OCRnx low byte, PORTx, DDRx, COMnx1 bit, pin bit), data-space addresses.
# Pin 13 is left out: the core puts it on timer 0, the smarig firmware on timer 1.
MEGA_PWM: dict[int, tuple[int, int, int, int, int, int]] = {
    2: (0x90, 0x9A, 0x2E, 0x2D, 5, 4),  # OC3B, PE4
    3: (0x90, 0x9C, 0x2E, 0x2D, 3, 5),  # OC3C, PE5
    4: (0x44, 0x48, 0x34, 0x33, 5, 5),  # OC0B, PG5
    5: (0x90, 0x98, 0x2E, 0x2D, 7, 3),  # OC3A, PE3
    6: (0xA0, 0xA8, 0x102, 0x101, 7, 3),  # OC4A, PH3
    7: (0xA0, 0xAA, 0x102, 0x101, 5, 4),  # OC4B, PH4
    8: (0xA0, 0xAC, 0x102, 0x101, 3, 5),  # OC4C, PH5
    9: (0xB0, 0xB4, 0x102, 0x101, 5, 6),  # OC2B, PH6
    10: (0xB0, 0xB3, 0x25, 0x24, 7, 4),  # OC2A, PB4
    11: (0x80, 0x88, 0x25, 0x24, 7, 5),  # OC1A, PB5
    12: (0x80, 0x8A, 0x25, 0x24, 5, 6),  # OC1B, PB6
}


def _pwm_wire(pin: int, taps: tuple[int, int, int]) -> WirePins:
    tccra, ocr, port, ddr, com, bit = MEGA_PWM[pin]
    return WirePins(pin, tccra, ocr, port, ddr, com, bit, taps)


@dataclass(frozen=True)
class PinMap:
    """Where a firmware drives and reads the wires, the displacement and the load.

    Attributes
    ----------
    name : str
    wires : tuple of WirePins
        In the plant's wire order (plant wire k is wired to ``wires[k]``).
    disp, load : int
        ADC channels of the displacement and the load cell.
    """

    name: str
    wires: tuple[WirePins, ...]
    disp: int = DISP_CHANNEL
    load: int = LOAD_CHANNEL

    def check(self, n_wires: int) -> None:
        """Raise AvrSimError when the map has too few wires or an ADC channel twice."""
        if n_wires > len(self.wires):
            raise AvrSimError(
                f"pin map {self.name}: {len(self.wires)} wire(s) mapped, the plant has {n_wires}"
            )
        used = [c for w in self.wires[:n_wires] for c in w.taps] + [self.disp, self.load]
        if len(set(used)) != len(used) or not all(0 <= c < N_CHANNELS for c in used):
            raise AvrSimError(
                f"pin map {self.name}: ADC channels {used}: expected distinct channels 0..15"
            )


SMARIG_PINS = PinMap("smarig", MEGA_WIRES)
#: The thesis's sketch: PWM 3, 4, 5; channel i's taps on A[i], A[i+3], A[i+6];
#: displacement A15, load A11.
THESIS_PINS = PinMap(
    "thesis",
    tuple(_pwm_wire(p, (i, i + 3, i + 6)) for i, p in enumerate((3, 4, 5))),
    disp=15,
    load=11,
)


def parse_pin_map(text: str) -> PinMap:
    """``smarig``, ``thesis`` or an explicit map ``PWM:A:A:A[,PWM:A:A:A...],disp:N,load:N``.

    Each ``PWM:A:A:A`` entry is one plant wire, in order: its PWM pin (2..12)
    and the ADC channels of its taps v1, v2, v3. ``disp`` and ``load`` default
    to the smarig firmware's A6 and A7.

    Raises
    ------
    AvrSimError
        Unknown name, malformed entry, a pin without PWM, or a repeated channel.
    """
    t = text.strip().lower()
    if t == "smarig":
        return SMARIG_PINS
    if t == "thesis":
        return THESIS_PINS
    wires: list[WirePins] = []
    disp, load = DISP_CHANNEL, LOAD_CHANNEL
    form = "smarig, thesis, or PWM:A:A:A per wire then disp:N,load:N (e.g. 4:1:4:7,disp:15,load:11)"
    for part in t.split(","):
        f = part.split(":")
        try:
            if f[0] in ("disp", "load") and len(f) == 2:
                if f[0] == "disp":
                    disp = int(f[1])
                else:
                    load = int(f[1])
                continue
            if len(f) != 4:
                raise ValueError(part)
            pin, a, b, c = (int(x) for x in f)
        except ValueError:
            raise AvrSimError(f"pins: bad entry {part!r}; expected {form}") from None
        if pin not in MEGA_PWM:
            raise AvrSimError(
                f"pins: pin {pin} has no PWM output here; expected one of {sorted(MEGA_PWM)}"
            )
        wires.append(_pwm_wire(pin, (a, b, c)))
    if not wires:
        raise AvrSimError(f"pins: no wire in {text!r}; expected {form}")
    pm = PinMap(text, tuple(wires), disp, load)
    pm.check(len(wires))
    return pm


class RunStop(IntEnum):
    """Why :meth:`AvrMachine.run` returned."""

    BUDGET = 0  # the requested cycles have run
    STALE_ADC = 1  # a conversion started on stale voltage tables
    TX = 2  # the device has sent the requested number of bytes
    HALTED = -1  # the simulated core stopped or crashed


def millivolts_for_count(count: int) -> int:
    """The input millivolts that simavr 1.6 converts to ``count`` (it truncates
    ``mV * 1023 / 5000``), so the firmware reads exactly the plant's ADC count."""
    c = min(max(int(count), 0), 1023)
    return (c * 5000 + 1022) // 1023


_MV = [millivolts_for_count(c) for c in range(1024)]


class AvrMachine:
    """One simulated ATmega2560 at 16 MHz, AVCC = AREF = 5 V.

    Parameters
    ----------
    elf : str or Path
        Firmware ELF file.
    n_wires : int
        How many of :data:`MEGA_WIRES` to watch (1..3).
    stale_s : float, s
        A conversion starting more than this after the last :meth:`set_tables`
        stops :meth:`run` with :attr:`RunStop.STALE_ADC`.
    pins : PinMap
        Where the firmware drives and reads each wire (default: the smarig firmware's).
    """

    def __init__(
        self, elf: str | Path, n_wires: int, stale_s: float = 1e-3, pins: PinMap = SMARIG_PINS
    ) -> None:
        if not 1 <= n_wires <= len(MEGA_WIRES):
            raise AvrSimError(f"AvrMachine: expected 1..{len(MEGA_WIRES)} wires, got {n_wires}")
        pins.check(n_wires)
        self.pins = pins
        path = Path(elf)
        if not path.is_file():
            raise AvrSimError(f"AvrMachine: expected a firmware ELF file, got {path} (missing)")
        self._lib = load_library()
        err = ctypes.create_string_buffer(256)
        h = self._lib.hx_new(str(path).encode(), F_CPU, err, len(err))
        if not h:
            raise AvrSimError(f"AvrMachine: {err.value.decode(errors='replace')}")
        self._h: ctypes.c_void_p | None = ctypes.c_void_p(h)
        self.n_wires = n_wires
        self.elf = path
        for k in range(n_wires):
            w = pins.wires[k]
            self._lib.hx_config_wire(
                self._h, k, w.tccra, w.com_bit, w.ocr, w.port, w.ddr, w.bit, *w.taps
            )
        self._lib.hx_set_stale_cycles(self._h, int(stale_s * F_CPU))
        self._on = (ctypes.c_double * n_wires)()
        self._table = (ctypes.c_uint16 * (N_CHANNELS * 2 * RING))()
        self._rbuf = ctypes.create_string_buffer(1 << 16)

    def close(self) -> None:
        """Free the simulated core."""
        if self._h:
            self._lib.hx_free(self._h)
            self._h = None

    def __del__(self) -> None:  # pragma: no cover - interpreter shutdown order varies
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------ time
    @property
    def cycle(self) -> int:
        """Cycles since power-up."""
        return int(self._lib.hx_cycle(self._h))

    @property
    def t_s(self) -> float:
        """Simulated time since power-up, s."""
        return self.cycle / F_CPU

    def reset(self) -> None:
        """Reset the board (RESET pin): the firmware restarts, the cycle count goes on."""
        self._lib.hx_reset(self._h)

    def run(self, cycles: int, tx_stop: int = 0) -> RunStop:
        """Run up to ``cycles`` cycles (see :class:`RunStop` for early returns;
        ``tx_stop``: stop once the device has sent that many bytes in total and
        its last byte ended a line)."""
        return RunStop(self._lib.hx_run(self._h, max(int(cycles), 0), int(tx_stop)))

    # ------------------------------------------------------------ analog
    def set_tables(
        self,
        taps_counts: Sequence[Sequence[Sequence[Sequence[int]]]],
        disp_count: int,
        load_count: int,
    ) -> None:
        """Give the ADC what each channel reads from now on, as ADC counts.

        Parameters
        ----------
        taps_counts : [wire][mosfet_on][conversion][tap] counts
            For each wire and MOSFET state (0 off, 1 on), :data:`RING` readings
            of (v1, v2, v3); successive conversions of a channel take them in turn.
        disp_count, load_count : int
            Displacement and load channel counts.
        """
        t = self._table
        mv = _MV
        for k in range(self.n_wires):
            chans = self.pins.wires[k].taps
            for s in (0, 1):
                readings = taps_counts[k][s]
                for r in range(RING):
                    v = readings[r]
                    for j in range(3):
                        t[(chans[j] * 2 + s) * RING + r] = mv[v[j]]
        d, lo = mv[min(max(disp_count, 0), 1023)], mv[min(max(load_count, 0), 1023)]
        for s in (0, 1):
            for r in range(RING):
                t[(self.pins.disp * 2 + s) * RING + r] = d
                t[(self.pins.load * 2 + s) * RING + r] = lo
        self._lib.hx_set_tables(self._h, t)

    def resolve_pending(self) -> int:
        """Feed the conversion that stopped :meth:`run` (-1 if none)."""
        return int(self._lib.hx_resolve_pending(self._h))

    def take_on_cycles(self) -> list[float]:
        """Per wire MOSFET on-cycles since the previous call."""
        self._lib.hx_take_on_cycles(self._h, self._on)
        return list(self._on)

    def level(self, k: int) -> int:
        """Wire ``k``'s drive now: 0 off, 255 forced on, else the PWM compare value."""
        return int(self._lib.hx_level_now(self._h, k))

    def peek(self, addr: int) -> int:
        """One byte of the data space (registers and RAM)."""
        return int(self._lib.hx_peek(self._h, addr))

    def poke_flash(self, addr: int, word: int) -> int:
        """Overwrite the program word at byte address ``addr``; returns the old word.

        For fault injection (a planted hang for the hardware-watchdog test).
        """
        old = int(self._lib.hx_poke_flash(self._h, addr, word))
        if old < 0:
            raise AvrSimError(f"poke_flash: expected an address inside the flash, got {addr:#x}")
        return old

    def conversions(self) -> tuple[int, int]:
        """(ADC conversions started, of which with the wire's MOSFET on)."""
        out = (ctypes.c_uint32 * 2)()
        self._lib.hx_counters(self._h, out)
        return int(out[0]), int(out[1])

    # ------------------------------------------------------------ UART0
    def uart_write(self, data: bytes) -> int:
        """Queue host bytes for the device's receiver; returns how many were queued."""
        return int(self._lib.hx_uart_write(self._h, bytes(data), len(data)))

    def uart_pending_in(self) -> int:
        """Host bytes queued and not yet delivered to the device."""
        return int(self._lib.hx_uart_pending_in(self._h))

    def uart_available(self) -> int:
        """Device bytes waiting to be read."""
        return int(self._lib.hx_uart_available(self._h))

    def uart_read(self, n: int = 1 << 16) -> bytes:
        """Take up to ``n`` device bytes."""
        n = min(n, len(self._rbuf))
        got = self._lib.hx_uart_read(self._h, self._rbuf, n)
        return self._rbuf.raw[:got]

    @property
    def tx_total(self) -> int:
        """Bytes the device has sent since power-up."""
        return int(self._lib.hx_tx_total(self._h))
