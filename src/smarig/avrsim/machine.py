"""A simulated ATmega2560 running a firmware ELF (ctypes over the C harness).

:class:`AvrMachine` knows the smarig pin map (docs/firmware.md) but nothing of
the plant: it runs cycles, exchanges UART0 bytes, takes voltage tables for the
ADC and reports every wire's MOSFET on-time. :class:`smarig.avrsim.loop.FirmwareInTheLoop`
couples it to the plant model.
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

from smarig.avrsim._lib import AvrSimError, load_library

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
    """

    def __init__(self, elf: str | Path, n_wires: int, stale_s: float = 1e-3) -> None:
        if not 1 <= n_wires <= len(MEGA_WIRES):
            raise AvrSimError(f"AvrMachine: expected 1..{len(MEGA_WIRES)} wires, got {n_wires}")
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
            w = MEGA_WIRES[k]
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
            chans = MEGA_WIRES[k].taps
            for s in (0, 1):
                readings = taps_counts[k][s]
                for r in range(RING):
                    v = readings[r]
                    for j in range(3):
                        t[(chans[j] * 2 + s) * RING + r] = mv[v[j]]
        d, lo = mv[min(max(disp_count, 0), 1023)], mv[min(max(load_count, 0), 1023)]
        for s in (0, 1):
            for r in range(RING):
                t[(DISP_CHANNEL * 2 + s) * RING + r] = d
                t[(LOAD_CHANNEL * 2 + s) * RING + r] = lo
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
