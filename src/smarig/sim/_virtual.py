"""What ``sim://`` and ``avrsim://`` ports share: a simulated board behind pyserial.

Subclasses set :attr:`SCHEME` and :attr:`ACCEPTED` (the URL grammar, parsed by
:func:`smarig.sim.url.parse_query`), keep their device in ``self._dev`` and
implement building their device (:meth:`_build_device`), its clock origin at power-up
(:meth:`_powered_up`) and the time-keeping (:meth:`read`, :meth:`write`,
:attr:`in_waiting`, :meth:`reset_device`). This base class holds the parts
that are the same for both: URL parsing, opening, the vanishing cable, the modem lines
(a DTR pulse resets the board, as on an Arduino Mega) and the settings that
have no effect on a simulated link.
"""

from __future__ import annotations

import logging
import time
from abc import abstractmethod
from typing import Any, ClassVar

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from smarig.errors import SmarigError
from smarig.sim.url import Param, UrlError, parse_query

log = logging.getLogger(__name__)


class VirtualSerial(SerialBase):
    """Base of the simulated-board ports (not a URL handler itself)."""

    SCHEME: ClassVar[str] = ""
    ACCEPTED: ClassVar[dict[str, Param]] = {}
    BAUDRATES = (9600, 19200, 38400, 57600, 115200, 230400, 250000, 500000, 1000000)

    is_open: bool

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._dev: Any = None
        self._opts: dict[str, Any] = {}
        self._vanished = False
        self._realtime = False
        self._wall0 = 0.0
        self._last_dtr = True
        super().__init__(*args, **kwargs)

    def from_url(self, url: str) -> dict[str, Any]:
        """Options of this scheme's URL; raises ``SerialException`` naming the accepted keys."""
        try:
            return parse_query(url, self.SCHEME, self.ACCEPTED)
        except UrlError as exc:
            raise SerialException(str(exc)) from exc

    def open(self) -> None:
        """Parse the URL, build the simulated board and power it up."""
        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        self._opts = self.from_url(self._port)
        try:
            self._dev = self._build_device(self._opts)
        except SmarigError as exc:
            raise SerialException(f"{self._port}: {exc}") from exc
        self._vanished = False
        self._realtime = self._opts["realtime"]
        self._wall0 = time.monotonic()
        self._last_dtr = True
        self._powered_up()
        self.is_open = True

    @abstractmethod
    def _build_device(self, opts: dict[str, Any]) -> Any:
        """The simulated board for the parsed URL options (a ``SmarigError`` names what)."""

    @abstractmethod
    def _powered_up(self) -> None:
        """Just built: set the device clock's origin and the options read per call."""

    def _reconfigure_port(self) -> None:
        """Settings (baud rate, parity, ...) are accepted and have no effect."""

    @property
    @abstractmethod
    def device_time_s(self) -> float:
        """Device clock now, s since the port was opened."""

    @abstractmethod
    def reset_device(self) -> None:
        """Reset the simulated board (seq 0, BOOT, duties 0)."""

    def _vanish(self) -> None:
        """The cable is pulled: every later read and write raises, as pyserial's do."""
        if not self._vanished:
            self._vanished = True
            log.info("%s:// port vanished at device time %.3f s", self.SCHEME, self.device_time_s)
        raise SerialException(
            "device reports readiness to read but returned no data (device disconnected or "
            f"multiple access on port?): {self.SCHEME}:// vanished at "
            f"vanish_s={self._opts['vanish_s']}"
        )

    def _write_vanished(self) -> SerialException:
        return SerialException(
            f"write failed: [Errno 5] Input/output error ({self.SCHEME}:// port vanished)"
        )

    def reset_output_buffer(self) -> None:
        """Nothing is recalled once written."""
        if not self.is_open:
            raise PortNotOpenError()

    # --------------------------------------------------------- modem lines

    def _update_dtr_state(self) -> None:
        """Asserting DTR again after releasing it resets the board, as on an Arduino Mega."""
        if self.is_open and self._dev is not None and self._dtr_state and not self._last_dtr:
            self.reset_device()
        self._last_dtr = bool(self._dtr_state)

    def _update_rts_state(self) -> None:
        """RTS has no effect."""

    def _update_break_state(self) -> None:
        """Break has no effect."""

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return True
