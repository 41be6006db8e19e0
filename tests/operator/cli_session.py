"""Run the ``smarig`` CLI as an operator does, under a pseudo-terminal or pipes."""

from __future__ import annotations

import fcntl
import os
import re
import select
import struct
import subprocess
import termios
import time

from _shared import ROOT, smarig_argv, src_env

ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b\][^\x07]*\x07")


def strip_ansi(text: str) -> str:
    return ANSI.sub("", text)


def cli_env(**extra: str) -> dict[str, str]:
    """:func:`_shared.src_env` without the variables that force or size a terminal."""
    env = {k: v for k, v in src_env().items() if k not in ("FORCE_COLOR", "NO_COLOR", "COLUMNS",
                                                           "LINES", "TTY_COMPATIBLE")}
    env.setdefault("TERM", "xterm-256color")
    env.update(extra)
    return env


def _take_terminal() -> None:
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


class PtyRun:
    """``smarig ...`` with stdin, stdout and stderr on a pty of ``cols`` x ``rows``."""

    def __init__(self, args: list[str], env: dict[str, str] | None = None, cols: int = 110,
                 rows: int = 40) -> None:
        self.master, slave = os.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))
        # the pty becomes the process's controlling terminal (as in a real shell), so
        # typing Ctrl-C (press_ctrl_c) makes the line discipline send SIGINT
        self.proc = subprocess.Popen(smarig_argv(*args), stdin=slave, stdout=slave, stderr=slave,
                                     env=env or cli_env(), cwd=ROOT, close_fds=True,
                                     start_new_session=True, preexec_fn=_take_terminal)
        os.close(slave)
        self.raw = b""

    def read_until(self, pattern: str | None = None, timeout_s: float = 30.0) -> bool:
        """Read output until ``pattern`` (regex on the text without escapes) or EOF."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if pattern and re.search(pattern, self.text):
                return True
            r, _, _ = select.select([self.master], [], [], 0.05)
            if not r:
                if self.proc.poll() is not None and pattern is None:
                    return True
                continue
            try:
                chunk = os.read(self.master, 65536)
            except OSError:  # EIO: every slave fd closed, the process is gone
                return pattern is None
            if not chunk:
                return pattern is None
            self.raw += chunk
        return False

    def press_ctrl_c(self) -> None:
        """Type Ctrl-C on the terminal (the byte 0x03, turned into SIGINT by the pty)."""
        os.write(self.master, b"\x03")

    @property
    def text(self) -> str:
        return strip_ansi(self.raw.decode("utf-8", "replace"))

    def finish(self, timeout_s: float = 30.0) -> int:
        self.read_until(None, timeout_s)
        rc = self.proc.wait(timeout=timeout_s)
        os.close(self.master)
        return rc


