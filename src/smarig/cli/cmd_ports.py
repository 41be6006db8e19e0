"""``smarig ports [--all] [--json]``: serial ports present, likely Arduino boards marked."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict

HINTS = (
    "no Arduino-like board found: check the USB cable (a charge-only cable shows nothing), "
    "that the board's power LED is on, and `dmesg | tail` right after plugging it in",
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "ports",
        help="list serial ports, marking likely Arduino boards",
        description="List serial ports with their description and USB VID:PID; "
        "'*' marks a likely Arduino board (or a CH340 / FTDI / CP210x clone). "
        "Pass the PORT column to `smarig run --port`.",
    )
    p.add_argument("--all", action="store_true",
                   help="also list ports with no hardware behind them (legacy /dev/ttyS*)")
    p.add_argument("--json", action="store_true", help="one JSON list, for scripts")
    p.set_defaults(func=run)


def port_lines(include_all: bool = False) -> list[str]:
    """The table ``smarig ports`` prints (also shown when ``smarig run`` finds no such port)."""
    from smarig.cli.ui.portscan import format_ports, list_ports

    ports = list_ports(include_all=include_all)
    lines = format_ports(ports)
    if not any(p.board for p in ports):
        lines += [f"hint: {h}" for h in HINTS]
    return lines


def run(args: argparse.Namespace) -> int:
    from smarig.cli.ui.portscan import list_ports

    if args.json:
        ports = list_ports(include_all=args.all)
        print(json.dumps([asdict(p) | {"usb_id": p.usb_id} for p in ports], indent=2))
        return 0
    for line in port_lines(include_all=args.all):
        print(line)
    return 0
