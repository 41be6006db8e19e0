"""pyserial URL handler ``sim://``: the emulated smarig firmware over the plant model.

URL grammar (docs/simulated-rig.md)::

    sim://[?key=value[&key=value...]]

    wires     preset names, comma separated       default sma1,sma2
    ambient   ambient temperature, °C              default: the presets' own
    seed      noise and jitter seed, 0..2**32-1    default 0
    noise     sensor noise 0/1                     default 1
    pulse     measurement pulse at power-up 0/1    default 1
    realtime  0 = virtual time, 1 = wall clock     default 0
    vanish_s  device time (s) after which the port vanishes   default none
    settle_s  idle time with measurement pulses before power-up, s   default 90
    firmware  smarig | legacy                      default smarig
    sketch    legacy only: stream | reply          default reply
              (stream: prints every pass; reply: silent until a command,
              then one line per command; docs/protocol.md, "Legacy firmware")
    channels  legacy only: the sketch channel (0..2) of each wire   default 0,1,2
    rate      power-up sample rate, 10..100 Hz     default 20
    substep_ms  longest plant integration step, ms  default: the plant's own (50 ms)

Registered by importing :mod:`smarig.transport` (``serial.protocol_handler_packages``)::

    port = serial.serial_for_url("sim://?wires=sma1,sma2&ambient=24&seed=1", timeout=1)

Time. With ``realtime=0`` the device clock advances only inside :meth:`Serial.read`:
a read that cannot be served from the buffer runs the device forward, by up to
``timeout`` seconds of device time (``timeout=None``: until ``size`` bytes;
``timeout=0``: until the next line when the buffer is empty, else not at all).
So a host doing ``read(max(1, in_waiting))`` gets one frame per sample and
answers before the next tick, as a fast host on the real board does. Writes
take effect at the current device time. With ``realtime=1`` the device clock
follows the wall clock from :meth:`open`, and reads wait as on a real port.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from serial.serialutil import PortNotOpenError, SerialException

from smarig.sim._virtual import VirtualSerial
from smarig.sim.url import (
    DEVICE_PARAMS,
    PLANT_PARAMS,
    Param,
    UrlError,
    boolean,
    choice,
    float_range,
    int_range,
    name_list,
    optional,
)

__all__ = ["ACCEPTED", "Serial"]

log = logging.getLogger(__name__)

ACCEPTED: dict[str, Param] = {
    "wires": Param(name_list, ("sma1", "sma2"), "<preset names, comma separated>"),
    **PLANT_PARAMS,
    "pulse": Param(boolean, True, "<0 or 1>"),
    **DEVICE_PARAMS,
    "firmware": Param(choice(("smarig", "legacy")), "smarig", "<smarig or legacy>"),
    "rate": Param(int_range(10, 100), 20, "<Hz, 10..100>"),
    "substep_ms": Param(optional(float_range(0.1, 50.0)), None, "<ms, 0.1..50>"),
    "sketch": Param(choice(("stream", "reply")), "reply", "<stream or reply (legacy firmware)>"),
    "channels": Param(optional(name_list), None, "<sketch channel 0..2 per wire, comma separated>"),
}


def settle_rig(rig: Any, settle_s: float, period_s: float, pulse: bool,
               pulse_s: float = 1.1e-3) -> None:
    """Idle the plant ``settle_s`` at duty 0 with the measurement pulse (if on), then
    restart its clock: a bench that has been streaming for a while starts its
    runs from that steady state, not from ambient (docs/simulated-rig.md)."""
    if settle_s <= 0.0 or not pulse:
        return
    from smarig.plant.experiments import settle

    settle(rig, settle_s, period_s, pulse_s)
    rig.t_s = 0.0


def build_device(opts: dict[str, Any], firmware: Any = None) -> Any:
    """The emulated firmware for parsed URL options (imports the plant lazily).

    ``firmware``: the class of the smarig firmware emulation (default
    :class:`smarig.sim.firmware.SmarigFirmware`; the sweeps' fast path passes a
    subclass that keeps the frames' fields instead of sending lines).
    """
    from smarig.plant import PRESETS, Rig  # lazy: an ImportError here must not hide sim://
    from smarig.sim.firmware import MAX_WIRES, SmarigFirmware
    from smarig.sim.legacy import LegacySketch

    names = opts["wires"]
    unknown = [n for n in names if n not in PRESETS and not n.startswith("file:")]
    if unknown:
        raise UrlError(
            f"wires: unknown preset {', '.join(map(repr, unknown))}; expected names among "
            f"{', '.join(PRESETS)} or file:PATH (a fitted preset), comma separated"
        )
    legacy = opts["firmware"] == "legacy"
    limit = 3 if legacy else MAX_WIRES
    if len(names) > limit:
        raise UrlError(
            f"wires: {len(names)} wires given; the {opts['firmware']} firmware drives 1..{limit}"
        )
    over = {} if opts["substep_ms"] is None else {"max_substep_s": opts["substep_ms"] * 1e-3}
    rig = Rig.from_presets(
        list(names), ambient_c=opts["ambient"], seed=opts["seed"], noise=opts["noise"], **over
    )
    pulse_on = legacy or opts["pulse"]
    settle_rig(rig, opts["settle_s"], 0.05 if legacy else 1.0 / opts["rate"], pulse_on)
    if legacy:
        chans = opts["channels"]
        try:
            ch = None if chans is None else [int(c) for c in chans]
            return LegacySketch(rig, reading=opts["sketch"], channels=ch)
        except ValueError as exc:
            raise UrlError(f"channels: {exc}") from None
    if opts["channels"] is not None:
        raise UrlError("channels: only the legacy firmware (firmware=legacy) takes a channel map")
    cls = SmarigFirmware if firmware is None else firmware
    return cls(rig, rate_hz=opts["rate"], pulse=opts["pulse"], seed=opts["seed"])


class Serial(VirtualSerial):
    """A simulated smarig rig behind a pyserial port (see the module docstring)."""

    SCHEME = "sim"
    ACCEPTED = ACCEPTED

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._vanish_us: int | None = None
        self._dev0_us = 0
        super().__init__(*args, **kwargs)

    # ------------------------------------------------------------- open/close

    def _build_device(self, opts: dict[str, Any]) -> Any:
        return build_device(opts)

    def _powered_up(self) -> None:
        """First frame at device time 0."""
        vanish = self._opts["vanish_s"]
        self._vanish_us = None if vanish is None else round(vanish * 1e6)
        self._dev0_us = self._dev.now_us
        log.info("sim:// opened: %s (%s firmware)", self._opts, self._opts["firmware"])

    def close(self) -> None:
        """Close the port (the emulated device is kept for inspection: :attr:`device`)."""
        self.is_open = False

    # ----------------------------------------------------------- inspection

    @property
    def device(self) -> Any:
        """The emulated firmware (:class:`~smarig.sim.firmware.SmarigFirmware` or legacy)."""
        return self._dev

    @property
    def plant(self) -> Any:
        """The plant model behind the device (``plant.truth()`` for tests)."""
        return None if self._dev is None else self._dev.plant

    @property
    def device_time_s(self) -> float:
        """Device clock now, s since the port was opened."""
        return 0.0 if self._dev is None else (self._dev.now_us - self._dev0_us) * 1e-6

    def reset_device(self) -> None:
        """Reset the emulated board (as a DTR pulse does to a Mega): seq 0, BOOT, duties 0."""
        if not self.is_open:
            raise PortNotOpenError()
        self._catch_up()
        self._dev.reset()

    # ------------------------------------------------------------------ time

    def _run(self, t_us: int) -> None:
        """Run the device to ``t_us``, or raise at the vanish time."""
        v = self._vanish_us
        if v is not None and t_us >= v + self._dev0_us:
            self._dev.run_until(v + self._dev0_us)
            self._vanish()
        self._dev.run_until(t_us)

    def _catch_up(self) -> None:
        """Realtime mode: bring the device clock to the wall clock. Vanished: raise."""
        if self._vanished:
            self._vanish()
        if self._realtime:
            self._run(self._dev0_us + round((time.monotonic() - self._wall0) * 1e6))

    # ------------------------------------------------------------------- I/O

    @property
    def in_waiting(self) -> int:
        """Bytes ready to read now (virtual mode: never advances time)."""
        if not self.is_open:
            raise PortNotOpenError()
        self._catch_up()
        return len(self._dev.out)

    def read(self, size: int = 1) -> bytes:
        """Read up to ``size`` bytes, as pyserial's ``read`` (see the module docstring for time)."""
        if not self.is_open:
            raise PortNotOpenError()
        self._catch_up()
        dev = self._dev
        out = dev.out
        if size > 0 and len(out) < size:
            if self._realtime:
                self._wait_realtime(size)
            else:
                self._advance_virtual(size)
        n = min(size, len(out))
        data = bytes(out[:n])
        del out[:n]
        return data

    def _advance_virtual(self, size: int) -> None:
        dev = self._dev
        out = dev.out
        timeout = self._timeout
        first_line_only = timeout == 0
        if first_line_only and out:
            return  # non-blocking read with bytes buffered: time stands still
        deadline = None if not timeout else dev.now_us + round(timeout * 1e6)
        while len(out) < size:
            t = dev.next_event_us()
            if deadline is not None and t > deadline:
                self._run(deadline)
                return
            self._run(t)
            if first_line_only and out:
                return

    def _wait_realtime(self, size: int) -> None:
        dev = self._dev
        timeout = self._timeout
        end = None if timeout is None else time.monotonic() + timeout
        while len(dev.out) < size and timeout != 0:
            now = time.monotonic()
            if end is not None and now >= end:
                return
            wake = self._wall0 + (dev.next_event_us() - self._dev0_us) * 1e-6
            if end is not None:
                wake = min(wake, end)
            if wake > now:
                time.sleep(wake - now)
            self._catch_up()

    def write(self, data: bytes) -> int:
        """Send bytes to the device; they arrive at the current device time."""
        if not self.is_open:
            raise PortNotOpenError()
        try:
            self._catch_up()
        except SerialException:
            raise self._write_vanished() from None
        data = bytes(data)
        self._dev.receive(data)
        return len(data)

    def flush(self) -> None:
        """Writes are delivered at once; nothing to wait for."""

    def reset_input_buffer(self) -> None:
        """Discard bytes received and not read."""
        if not self.is_open:
            raise PortNotOpenError()
        self._catch_up()
        self._dev.out.clear()

    @property
    def out_waiting(self) -> int:
        return 0
