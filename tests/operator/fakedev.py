"""A fake smarig board behind a real pseudo-terminal, for bench-failure tests.

:class:`PtyDevice` opens a pty pair; the host opens :attr:`PtyDevice.path`
(``/dev/pts/N``) exactly as it opens ``/dev/ttyACM0``, through pyserial. A
thread serves the master side with the emulated firmware
(:class:`smarig.sim.firmware.SmarigFirmware`) paced to the wall clock, and can
misbehave on purpose: answer the hello with another protocol version, never
answer it, reset the board mid-run, or stop sending frames. Every command line
the host sends is parsed (:func:`smarig.protocol.parse_command`) and kept in
:attr:`PtyDevice.commands`, so tests check that duties 0 were commanded.
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty

from smarig.plant import Rig
from smarig.protocol import CommandRejected, SetDuties, Stop, parse_command
from smarig.sim.firmware import SmarigFirmware
from smarig.types import Hello


class _Firmware(SmarigFirmware):
    """The emulated firmware with a hello that can claim another protocol version."""

    protocol_version: int | None = None

    def hello(self) -> Hello:
        h = super().hello()
        if self.protocol_version is None:
            return h
        return Hello(h.firmware, h.firmware_version, self.protocol_version, h.n_wires,
                     h.rate_hz, h.watchdog_ms, h.pulse, h.pulse_us, h.pins)


class PtyDevice:
    """A fake board on a pty (see the module docstring).

    Parameters
    ----------
    wires : list of str
        Plant presets, one per wire channel.
    protocol_version : int or None
        Claim this protocol version in the hello (None: the real one).
    answer_hello : bool
        False: never answer ``H`` (and send no frames until a hello was answered,
        as a board running some other sketch that prints nothing).
    reset_at_s, silent_at_s : float or None
        Wall seconds after the first answered hello at which the board resets
        (next frame has seq 0 and BOOT), or stops sending anything.
    """

    def __init__(self, wires=("sma1",), protocol_version=None, answer_hello=True,
                 reset_at_s=None, silent_at_s=None) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        rig = Rig.from_presets(list(wires), ambient_c=24.0, seed=1, noise=True)
        self.fw = _Firmware(rig)
        self.fw.protocol_version = protocol_version
        self.answer_hello = answer_hello
        self.reset_at_s = reset_at_s
        self.silent_at_s = silent_at_s
        self.commands: list[tuple[float, object]] = []  # (wall s since start, command)
        self.rejected: list[bytes] = []
        self.hello_at: float | None = None
        self.frames_sent = 0
        self._rx = b""
        self._stop = threading.Event()
        self._t0 = time.monotonic()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def __enter__(self) -> PtyDevice:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass

    # ------------------------------------------------------------ inspection

    def sent(self, kind: type) -> list[object]:
        return [c for _, c in self.commands if isinstance(c, kind)]

    def zeroed_after(self, t: float = 0.0) -> bool:
        """Whether ``S`` and then ``D`` with every duty 0 came in after wall time ``t``."""
        cmds = [c for tc, c in self.commands if tc >= t]
        for i, c in enumerate(cmds):
            if isinstance(c, Stop):
                return any(isinstance(d, SetDuties) and not any(d.duties) for d in cmds[i + 1:])
        return False

    def wait_for(self, pred, timeout_s: float = 10.0) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.02)
        return False

    # ------------------------------------------------------------ the board

    def _now(self) -> float:
        return time.monotonic() - self._t0

    def _lines_in(self, data: bytes) -> bytes:
        """Record the host's command lines; return what the firmware should see."""
        self._rx += data
        keep = b""
        while b"\n" in self._rx:
            line, self._rx = self._rx.split(b"\n", 1)
            raw = line.rstrip(b"\r")
            try:
                cmd = parse_command(raw, self.fw.n_wires)
            except CommandRejected:
                self.rejected.append(raw)
                cmd = None
            if cmd is not None:
                self.commands.append((self._now(), cmd))
                if type(cmd).__name__ == "HelloRequest" and not self.answer_hello:
                    continue
                if type(cmd).__name__ == "HelloRequest" and self.hello_at is None:
                    self.hello_at = self._now()
            keep += line + b"\n"
        return keep

    def _serve(self) -> None:
        fw = self.fw
        did_reset = False
        while not self._stop.is_set():
            try:
                r, _, _ = select.select([self.master], [], [], 0.002)
            except (OSError, ValueError):
                return
            if r:
                try:
                    data = os.read(self.master, 4096)
                except OSError:
                    data = b""
                if data:
                    fw.receive(self._lines_in(data))
            fw.run_until(round(self._now() * 1e6))
            since = None if self.hello_at is None else self._now() - self.hello_at
            if since is not None and self.reset_at_s is not None and not did_reset \
                    and since >= self.reset_at_s:
                did_reset = True
                fw.reset()
            if since is None or (self.silent_at_s is not None and since >= self.silent_at_s):
                fw.out.clear()  # nothing before the hello, nothing once silent
                continue
            if fw.out:
                out = bytes(fw.out)
                fw.out.clear()
                self.frames_sent += out.count(b"F,")
                try:
                    os.write(self.master, out)
                except OSError:
                    pass
