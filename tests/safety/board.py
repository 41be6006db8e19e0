"""A simulated smarig board in its own process, behind a pty, with faults on demand.

Run as ``python board.py LOG [--wires sma1] [--t0-ms N]``: prints the pty's path on
stdout, then serves the emulated firmware (:class:`smarig.sim.firmware.SmarigFirmware`
over the plant, paced to the wall clock) until stdin closes. Killing the host
does not kill the board: it keeps running its watchdog, as a real Mega does.

Faults arrive as lines on stdin (each is logged with its time):

- ``freeze``: t_ms stops advancing while seq keeps counting
- ``jump MS``: t_ms jumps ahead by MS from now on
- ``stall``: the board stops reading (``tcflow(TCOOFF)`` on its side of the pty),
  so the host's writes block; frames keep coming
- ``spam``: no more frames, only well-formed ``E`` lines (valid CRC)
- ``silent``: nothing at all
- ``garbage N``: N random byte runs mixed between frames

LOG gets one JSON object per line: ``{"t": monotonic_s, "kind": ..., ...}`` with
kinds ``start``, ``cmd`` (every parsed command), ``duties`` (each change of the
applied duties, including the watchdog's), ``temp`` (true wire temperatures,
every 0.1 s) and ``fault``. ``time.monotonic`` is the system-wide clock, so the
test compares these times with its own.
"""

from __future__ import annotations

import json
import os
import random
import select
import sys
import termios
import time
import tty
from binascii import crc_hqx

from smarig.plant import Rig
from smarig.protocol import CommandRejected, parse_command
from smarig.protocol.lines import DeviceReportedError, ErrorCode, format_error
from smarig.sim.firmware import SmarigFirmware


def _reseal(line: bytes, t_ms: int) -> bytes:
    body = line.split(b"*", 1)[0]
    f = body.split(b",")
    f[2] = b"%d" % (t_ms % 2**32)
    body = b",".join(f)
    return b"%s*%04X\r\n" % (body, crc_hqx(body, 0))


def main() -> None:
    log_path = sys.argv[1]
    args = sys.argv[2:]
    wires = ["sma1"]
    t0_ms = 0
    wrap_in: int | None = None
    while args:
        a = args.pop(0)
        if a == "--wires":
            wires = args.pop(0).split(",")
        elif a == "--t0-ms":
            t0_ms = int(args.pop(0))
        elif a == "--wrap-in-ms":  # t_ms wraps this long after the host's first H
            wrap_in = int(args.pop(0))
    log = open(log_path, "a", buffering=1)  # noqa: SIM115

    def note(kind: str, **kw) -> None:
        log.write(json.dumps({"t": time.monotonic(), "kind": kind, **kw}) + "\n")

    master, slave = os.openpty()
    tty.setraw(slave)
    rig = Rig.from_presets(wires, ambient_c=24.0, seed=1, noise=True)
    fw = SmarigFirmware(rig)
    t_start = time.monotonic()
    print(os.ttyname(slave), flush=True)
    note("start", path=os.ttyname(slave))
    rx = b""
    duties = list(fw.duties)
    mode = "normal"
    freeze_at: int | None = None
    jump = 0
    garbage = 0
    rng = random.Random(7)
    next_temp = 0.0
    stdin = sys.stdin.fileno()
    while True:
        r, _, _ = select.select([master, stdin], [], [], 0.002)
        now = time.monotonic()
        if stdin in r:
            line = os.read(stdin, 4096)
            if not line:
                return
            for cmd in line.decode().split("\n"):
                if not cmd.strip():
                    continue
                note("fault", what=cmd.strip())
                word, *rest = cmd.split()
                if word == "stall":
                    termios.tcflow(slave, termios.TCOOFF)
                    mode = "stall"
                elif word == "freeze":
                    freeze_at = None
                    mode = "freeze"
                elif word == "jump":
                    jump += int(rest[0])
                elif word in ("spam", "silent"):
                    mode = word
                elif word == "garbage":
                    garbage += int(rest[0])
        if master in r and mode != "stall":
            try:
                data = os.read(master, 4096)
            except OSError:
                data = b""
            rx += data
            while b"\n" in rx:
                ln, rx = rx.split(b"\n", 1)
                raw = ln.rstrip(b"\r")
                try:
                    c = parse_command(raw, fw.n_wires)
                except CommandRejected:
                    c = None
                if c is not None:
                    note("cmd", cmd=type(c).__name__, args=repr(c))
                    if wrap_in is not None and type(c).__name__ == "HelloRequest":
                        t0_ms = 2**32 - fw.millis() - wrap_in
                        wrap_in = None
                fw.receive(ln + b"\n")
        fw.run_until(round((now - t_start) * 1e6))
        if fw.duties != duties:
            duties = list(fw.duties)
            note("duties", duties=duties, wd=fw._wd_tripped)
        if now >= next_temp:
            next_temp = now + 0.1
            note("temp", c=[round(x, 2) for x in rig.truth().temperature_c])
        if not fw.out:
            continue
        out = bytes(fw.out)
        fw.out.clear()
        if mode == "silent":
            continue
        if mode == "spam":
            e = format_error(DeviceReportedError(ErrorCode.CRC, "bad"))
            out = e * max(1, out.count(b"\n"))
        else:
            lines = out.split(b"\r\n")
            res = []
            for ln in lines:
                if ln.startswith(b"F,"):
                    t_ms = int(ln.split(b",")[2]) + t0_ms + jump
                    if mode == "freeze":
                        freeze_at = t_ms if freeze_at is None else freeze_at
                        t_ms = freeze_at
                    if t_ms != int(ln.split(b",")[2]) or t0_ms:
                        ln = _reseal(ln, t_ms).rstrip(b"\r\n")
                    if garbage > 0:
                        garbage -= 1
                        res.append(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80))))
                res.append(ln)
            out = b"\r\n".join(res)
        try:
            os.write(master, out)
        except OSError:
            pass


if __name__ == "__main__":
    main()
