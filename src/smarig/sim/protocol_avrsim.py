"""pyserial URL handler ``avrsim://``: the real firmware ELF in simavr over the plant model.

URL grammar (docs/firmware.md)::

    avrsim://[?key=value[&key=value...]]

    wires     preset names, comma separated (1..3)   default sma1,sma2
    ambient   ambient temperature, °C                default: the presets' own
    seed      sensor-noise seed, 0..2**32-1          default 0
    noise     sensor noise 0/1                       default 1
    realtime  0 = virtual time, 1 = wall clock       default 0
    vanish_s  device time (s) after which the port vanishes   default none
    settle_s  idle time with measurement pulses before power-up, s   default 90
    elf       firmware ELF path                      default: the build for the
                                                     wire count, made with make if missing
    pins      pin map: smarig | thesis | PWM:A:A:A[,...][,disp:N][,load:N]
                                                     default smarig (thesis: PWM 3,4,5,
                                                     taps A[i],A[i+3],A[i+6], disp A15,
                                                     load A11; one PWM:A:A:A per plant wire)

The power-up state (20 Hz, pulse on, watchdog 300 ms) is the firmware's own,
so ``sim://``'s ``pulse``, ``rate`` and ``firmware`` keys do not apply here.

Registered by importing :mod:`smarig.transport` (``serial.protocol_handler_packages``)::

    port = serial.serial_for_url("avrsim://?wires=sma1,sma2&ambient=24", timeout=1)

Time, as for ``sim://``: with ``realtime=0`` the simulated board runs only
inside :meth:`Serial.read`, by up to ``timeout`` seconds of device time
(``timeout=None``: until ``size`` bytes; ``timeout=0``: until the next line
when the buffer is empty, else not at all), and stops at the end of the line
that completes the request. Writes are queued to the board's receiver at the
current device time and reach the firmware at the baud rate. With
``realtime=1`` the board follows the wall clock from :meth:`open`.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from serial.serialutil import PortNotOpenError, SerialException

from smarig.sim._virtual import VirtualSerial
from smarig.sim.url import (
    DEVICE_PARAMS,
    PLANT_PARAMS,  # the URL parser shared with sim://
    Param,
    UrlError,
    name_list,
    optional,
)

__all__ = ["ACCEPTED", "Serial"]

log = logging.getLogger(__name__)


ACCEPTED: dict[str, Param] = {
    "wires": Param(name_list, ("sma1", "sma2"), "<preset names, comma separated, 1..3>"),
    **PLANT_PARAMS,
    **DEVICE_PARAMS,
    "elf": Param(optional(str), None, "<path of a firmware ELF>"),
    "pins": Param(str, "smarig", "<smarig, thesis or PWM:A:A:A,...,disp:N,load:N>"),
}

_SLICE_S = 0.05  # longest uninterrupted simulation slice inside one read, s
_NONBLOCK_MAX_S = 1.0  # longest device time a non-blocking read may simulate, s
_F_CPU = 16_000_000  # the ATmega2560 clock, Hz (smarig.sim.avr.machine.F_CPU)


def _build(opts: dict[str, Any]) -> Any:
    """The firmware-in-the-loop bench for parsed URL options."""
    from smarig.plant import PRESETS, Rig
    from smarig.sim.avr import FirmwareInTheLoop, build_firmware
    from smarig.sim.avr.firmware import MAX_FIRMWARE_WIRES

    names = opts["wires"]
    unknown = [n for n in names if n not in PRESETS and not n.startswith("file:")]
    if unknown:
        raise UrlError(
            f"wires: unknown preset {', '.join(map(repr, unknown))}; expected names among "
            f"{', '.join(PRESETS)} or file:PATH (a fitted preset), comma separated"
        )
    if len(names) > MAX_FIRMWARE_WIRES:
        raise UrlError(
            f"wires: {len(names)} wires given; the firmware drives 1..{MAX_FIRMWARE_WIRES}"
        )
    from smarig.sim.avr.machine import parse_pin_map

    pins = parse_pin_map(opts["pins"])
    pins.check(len(names))
    if pins.name != "smarig" and not opts["elf"]:
        raise UrlError(f"pins={opts['pins']}: give the firmware that uses these pins (elf=...)")
    elf = opts["elf"] or build_firmware(len(names))
    rig = Rig.from_presets(
        list(names), ambient_c=opts["ambient"], seed=opts["seed"], noise=opts["noise"]
    )
    from smarig.sim.protocol_sim import settle_rig

    settle_rig(rig, opts["settle_s"], 0.05, True)  # the firmware boots at 20 Hz, pulse on
    return FirmwareInTheLoop(rig, elf, pins=pins)


class Serial(VirtualSerial):
    """The real firmware on a simulated Mega behind a pyserial port (see the module docstring)."""

    SCHEME = "avrsim"
    ACCEPTED = ACCEPTED

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._buf = bytearray()
        self._vanish_s: float | None = None
        self._dev0_s = 0.0
        super().__init__(*args, **kwargs)

    # ------------------------------------------------------------- open/close

    def _build_device(self, opts: dict[str, Any]) -> Any:
        """Load the ELF into a simulated Mega."""
        return _build(opts)

    def _powered_up(self) -> None:
        self._buf = bytearray()
        self._vanish_s = self._opts["vanish_s"]
        self._dev0_s = self._dev.t_s
        log.info("avrsim:// opened: %s, firmware %s", self._opts, self._dev.machine.elf)

    def close(self) -> None:
        """Close the port (the bench is kept for inspection: :attr:`bench`)."""
        self.is_open = False

    # ----------------------------------------------------------- inspection

    @property
    def bench(self) -> Any:
        """The :class:`~smarig.sim.avr.FirmwareInTheLoop` behind the port."""
        return self._dev

    @property
    def plant(self) -> Any:
        """The plant model, stepped up to the device time now (``plant.truth()`` for tests)."""
        if self._dev is None:
            return None
        self._dev.sync()
        return self._dev.plant

    @property
    def device_time_s(self) -> float:
        """Simulated time since the port was opened, s."""
        return 0.0 if self._dev is None else self._dev.t_s - self._dev0_s

    def reset_device(self) -> None:
        """Reset the simulated board (as a DTR pulse does to a Mega)."""
        if not self.is_open:
            raise PortNotOpenError()
        self._catch_up()
        self._dev.machine.reset()

    # ------------------------------------------------------------------ time

    def _advance(self, dt_s: float, until_rx: int = 0) -> None:
        """Run the board ``dt_s`` seconds (or until ``until_rx`` bytes are buffered),
        stopping at the vanish time."""
        b = self._dev
        if self._vanish_s is not None:
            left = self._vanish_s - self.device_time_s
            if left <= 0:
                self._vanish()
            if dt_s >= left:
                b.advance(left)
                self._buf += b.read()
                self._vanish()
        need = max(until_rx - len(self._buf), 0) if until_rx else 0
        if until_rx and need == 0:
            return
        b.advance(dt_s, until_rx=need)
        self._buf += b.read()

    def _catch_up(self) -> None:
        """Realtime mode: bring the board's clock to the wall clock. Vanished: raise."""
        if self._vanished:
            self._vanish()
        if self._realtime:
            lag = (time.monotonic() - self._wall0) - self.device_time_s
            if lag > 0:
                self._advance(lag)

    # ------------------------------------------------------------------- I/O

    @property
    def in_waiting(self) -> int:
        """Bytes ready to read now (virtual mode: never advances time)."""
        if not self.is_open:
            raise PortNotOpenError()
        self._catch_up()
        return len(self._buf)

    def read(self, size: int = 1) -> bytes:
        """Read up to ``size`` bytes, as pyserial's ``read`` (see the module docstring for time)."""
        if not self.is_open:
            raise PortNotOpenError()
        self._catch_up()
        if size > 0 and len(self._buf) < size:
            if self._realtime:
                self._wait_realtime(size)
            else:
                self._advance_virtual(size)
        n = min(size, len(self._buf))
        data = bytes(self._buf[:n])
        del self._buf[:n]
        return data

    def _advance_virtual(self, size: int) -> None:
        timeout = self._timeout
        if timeout == 0:
            if not self._buf:
                # up to one line, but never more than _NONBLOCK_MAX_S of device time:
                # a board that sends nothing must not hold a non-blocking read
                t_end = self.device_time_s + _NONBLOCK_MAX_S
                while b"\n" not in self._buf and self.device_time_s < t_end:
                    # one more byte each time: a slice may end inside a line
                    self._advance(_SLICE_S, until_rx=len(self._buf) + 1)
            return
        end = None if timeout is None else self.device_time_s + timeout
        while len(self._buf) < size:
            step = _SLICE_S
            if end is not None:
                step = min(step, end - self.device_time_s)
                # a step under one CPU cycle rounds to no time at all: the timeout is
                # reached (without this a silent board made the read spin forever)
                if step * _F_CPU < 1.0:
                    return
            self._advance(step, until_rx=size)

    def _wait_realtime(self, size: int) -> None:
        timeout = self._timeout
        end = None if timeout is None else time.monotonic() + timeout
        while len(self._buf) < size and timeout != 0:
            if end is not None and time.monotonic() >= end:
                return
            time.sleep(0.002)
            self._catch_up()

    def write(self, data: bytes) -> int:
        """Queue bytes for the board's receiver (they arrive at the baud rate)."""
        if not self.is_open:
            raise PortNotOpenError()
        try:
            self._catch_up()
        except SerialException:
            raise self._write_vanished() from None
        data = bytes(data)
        queued = self._dev.write(data)
        if queued < len(data):
            raise SerialException(
                f"write failed: avrsim:// receive queue full ({queued} of {len(data)} bytes queued)"
            )
        return len(data)

    def flush(self) -> None:
        """Queued bytes reach the firmware as simulated time passes; nothing to wait for."""

    def reset_input_buffer(self) -> None:
        """Discard bytes received and not read."""
        if not self.is_open:
            raise PortNotOpenError()
        self._catch_up()
        self._buf.clear()
        self._dev.read()

    @property
    def out_waiting(self) -> int:
        return 0 if self._dev is None else self._dev.machine.uart_pending_in()
