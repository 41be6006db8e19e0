"""Serial ports present on this machine, with the likely Arduino boards marked.

Uses :func:`serial.tools.list_ports.comports` (pyserial), which reads sysfs on
Linux, IOKit on macOS and SetupAPI on Windows. A board is "likely an Arduino"
when its USB vendor:product id is one the Arduino boards or their common clones
use (:data:`KNOWN_BOARDS`, :data:`KNOWN_VENDORS`).

Example
-------
>>> from smarig.cli.ui.portscan import list_ports
>>> [p.device for p in list_ports() if p.board]   # doctest: +SKIP
['/dev/ttyACM0']
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

log = logging.getLogger(__name__)

__all__ = ["KNOWN_BOARDS", "KNOWN_VENDORS", "PortInfo", "board_name", "format_ports", "list_ports"]

#: (vid, pid) -> board name, for the boards a smarig rig is built on and the
#: USB-serial bridges the usual clones carry.
KNOWN_BOARDS: dict[tuple[int, int], str] = {
    (0x2341, 0x0010): "Arduino Mega 2560",
    (0x2341, 0x0042): "Arduino Mega 2560 R3",
    (0x2341, 0x0210): "Arduino Mega ADK",
    (0x2341, 0x0242): "Arduino Mega 2560 R3 (DFU)",
    (0x2341, 0x0001): "Arduino Uno",
    (0x2341, 0x0043): "Arduino Uno R3",
    (0x2341, 0x8036): "Arduino Leonardo",
    (0x2A03, 0x0010): "Arduino Mega 2560 (arduino.org)",
    (0x2A03, 0x0042): "Arduino Mega 2560 R3 (arduino.org)",
    (0x2A03, 0x0043): "Arduino Uno R3 (arduino.org)",
    (0x1A86, 0x7523): "CH340 USB-serial (Arduino clone)",
    (0x1A86, 0x55D4): "CH9102 USB-serial (Arduino clone)",
    (0x0403, 0x6001): "FTDI FT232R USB-serial (Arduino clone or older board)",
    (0x10C4, 0xEA60): "CP210x USB-serial (Arduino clone)",
}

#: vid -> maker, for boards of these vendors whose pid is not in KNOWN_BOARDS.
KNOWN_VENDORS: dict[int, str] = {
    0x2341: "Arduino board",
    0x2A03: "Arduino board (arduino.org)",
}


@dataclass(frozen=True)
class PortInfo:
    """One serial port.

    Attributes
    ----------
    device : str
        Path to open, e.g. ``/dev/ttyACM0`` or ``COM3``.
    description : str
        Human-readable name from the OS (``n/a`` when it has none).
    vid, pid : int or None
        USB vendor and product id (``None`` for non-USB ports).
    serial_number, manufacturer : str or None
        From the USB descriptor.
    board : str
        Likely board (e.g. ``Arduino Mega 2560 R3``), ``""`` when not recognised.
    by_id : str or None
        A stable ``/dev/serial/by-id/...`` link to this device, if the OS made one.
    """

    device: str
    description: str
    vid: int | None = None
    pid: int | None = None
    serial_number: str | None = None
    manufacturer: str | None = None
    board: str = ""
    by_id: str | None = None

    @property
    def usb_id(self) -> str:
        """``VID:PID`` in hex, or ``""`` for a non-USB port."""
        if self.vid is None or self.pid is None:
            return ""
        return f"{self.vid:04X}:{self.pid:04X}"


def board_name(vid: int | None, pid: int | None) -> str:
    """The likely board for a USB id, ``""`` when it is not an Arduino-like one."""
    if vid is None:
        return ""
    if pid is not None and (vid, pid) in KNOWN_BOARDS:
        return KNOWN_BOARDS[(vid, pid)]
    return KNOWN_VENDORS.get(vid, "")


def _by_id_links(directory: Path = Path("/dev/serial/by-id")) -> dict[str, str]:
    """Resolved device path -> its ``/dev/serial/by-id`` link (Linux only)."""
    links: dict[str, str] = {}
    try:
        entries = list(directory.iterdir())
    except OSError:
        return links
    for link in entries:
        try:
            links[os.path.realpath(link)] = str(link)
        except OSError:  # pragma: no cover - a link vanishing while we read
            continue
    return links


def port_info(raw: object, links: dict[str, str]) -> PortInfo:
    """One pyserial ``ListPortInfo`` as a :class:`PortInfo` (``links``: device -> /dev/serial/by-id)."""
    vid = getattr(raw, "vid", None)
    pid = getattr(raw, "pid", None)
    device = str(getattr(raw, "device", ""))
    return PortInfo(
        device=device,
        description=str(getattr(raw, "description", "") or "n/a"),
        vid=vid,
        pid=pid,
        serial_number=getattr(raw, "serial_number", None),
        manufacturer=getattr(raw, "manufacturer", None),
        board=board_name(vid, pid),
        by_id=links.get(os.path.realpath(device)) if device else None,
    )


def list_ports(include_all: bool = False) -> list[PortInfo]:
    """Serial ports present now, likely Arduino boards first.

    Parameters
    ----------
    include_all : bool
        Also list ports with no hardware behind them (legacy ``/dev/ttyS*``
        with description ``n/a``), which pyserial reports on most PCs.

    Returns
    -------
    list of PortInfo
    """
    from serial.tools import list_ports as lp  # pyserial; imported late, the CLI starts faster

    links = _by_id_links()
    ports = [port_info(p, links) for p in lp.comports()]
    if not include_all:
        ports = [p for p in ports if p.vid is not None or p.description not in ("n/a", "")]
    ports.sort(key=lambda p: (not p.board, p.device))
    log.debug("found %d serial port(s)", len(ports))
    return ports


def format_ports(ports: Iterable[PortInfo]) -> list[str]:
    """Aligned text lines, one per port; ``*`` marks a likely Arduino board.

    Returns ``["(no serial ports found)"]`` when there are none.
    """
    rows = [
        (
            "*" if p.board else " ",
            p.device,
            p.usb_id or "-",
            p.description,
            p.board or "",
            p.by_id or "",
        )
        for p in ports
    ]
    if not rows:
        return ["(no serial ports found)"]
    header = (" ", "PORT", "USB ID", "DESCRIPTION", "LIKELY BOARD", "STABLE NAME")
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    return [
        "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
        for r in [header, *rows]
    ]
