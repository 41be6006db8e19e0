"""Signals during a run: every one of them ends in the runner's safe stop.

:class:`RunSignals` is installed around :meth:`smarig.runner.Runner.run` (the
runner installs a quiet one itself when none is given and it runs on the main
thread). The protocol:

- ``SIGTERM``, ``SIGHUP`` (terminal closed, SSH dropped) and ``SIGQUIT``
  (Ctrl-\\\\): a graceful stop, as a first Ctrl-C: the loop ends at its next
  poll (at most one read timeout, 0.25 s) and the safe stop commands ``S``
  and ``D,0...``. Repeating them changes nothing.
- First ``SIGINT`` (Ctrl-C): the same graceful stop, with a line on stderr.
- Second ``SIGINT`` within 3 s: "stop at once": a single
  :class:`KeyboardInterrupt`, raised only while the run has not begun its safe
  stop, and only once. The runner catches it wherever it lands (its body is
  wrapped twice, see ``Runner.run``), so it can never skip the safe stop.
- Once the safe stop has begun (:attr:`RunSignals.safe_stop_begun`), every
  signal is acknowledged and ignored: nothing interrupts ``S`` / ``D,0``, the
  close of the record or the summary.
- After the run (:attr:`RunSignals.finished`), presses within 3 s of the last
  one are swallowed (an operator hammering Ctrl-C does not get a traceback);
  once the record is closed (:attr:`RunSignals.record_closed`) a press stops
  waiting for the live views.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

SECOND_PRESS_S = 3.0  # a second Ctrl-C within this many seconds stops at once

#: Signals handled like SIGTERM, with the reason recorded in summary.json.
GRACEFUL = {
    "SIGTERM": "terminated by SIGTERM",
    "SIGHUP": "terminated by SIGHUP (terminal closed or connection dropped)",
    "SIGQUIT": "terminated by SIGQUIT",
}


def _stderr(msg: str) -> None:
    try:
        print(msg, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # stderr gone with the terminal (SIGHUP)
        pass


class RunSignals:
    """Signal handlers for one run (see the module docstring).

    Parameters
    ----------
    stop : StopFlag
        Set on the first signal.
    say : callable or None
        ``say(text)`` for operator messages (default: stderr); ``quiet=True``
        drops them.
    quiet : bool
        Say nothing.
    """

    def __init__(self, stop: Any, say: Callable[[str], None] | None = None,
                 quiet: bool = False) -> None:
        self.stop = stop
        self.say = (lambda _m: None) if quiet else (say or _stderr)
        self.first = 0.0
        self.last = 0.0
        self.hard = False
        self.finished = False
        self.safe_stop_begun = False  # set by the runner before its S
        self.record_closed = False  # heaters off, record closed: only live views left
        self.received: list[str] = []  # names of the signals seen, in order
        self._old: dict[int, Any] = {}

    # ------------------------------------------------------------ install

    @staticmethod
    def can_install() -> bool:
        return threading.current_thread() is threading.main_thread()

    def __enter__(self) -> RunSignals:
        self.install()
        return self

    def __exit__(self, *exc: object) -> None:
        self.finished = True
        self.restore()

    def install(self) -> None:
        self._old[signal.SIGINT] = signal.signal(signal.SIGINT, self._int)
        for name in GRACEFUL:
            sig = getattr(signal, name, None)
            if sig is not None:
                self._old[sig] = signal.signal(sig, self._term)

    def restore(self, keep: bool = True) -> None:
        """Put the previous handlers back. With ``keep`` (the CLI, whose process is about
        to exit), once a signal came ours stay: SIGINT for 3 s after the last press, the
        others for good, so a repeated SIGTERM does not kill it while it prints its
        report. ``keep=False`` (a runner inside a longer-lived program) restores all."""
        for sig, old in list(self._old.items()):
            if keep and sig == signal.SIGINT and self.last:
                continue
            if keep and sig != signal.SIGINT and self.received:
                continue
            signal.signal(sig, old)
            del self._old[sig]

    # ------------------------------------------------------------ handlers

    def _int(self, signum: int, frame: Any) -> None:
        now = time.monotonic()
        self.received.append("SIGINT")
        if self.finished:
            if now - self.last < SECOND_PRESS_S:
                self.last = now
                return
            old = self._old.pop(signal.SIGINT, signal.default_int_handler)
            signal.signal(signal.SIGINT, old)
            if callable(old):
                old(signum, frame)
            return
        self.last = now
        if self.record_closed:
            self.say("record closed, heaters off: not waiting for the live views")
            raise KeyboardInterrupt
        if self.hard or self.safe_stop_begun:
            self.say("already stopping: the heaters are being commanded off")
            return
        if self.first and now - self.first < SECOND_PRESS_S:
            self.hard = True  # before raising: at most one KeyboardInterrupt per run
            self.say("stopping at once (heaters off)")
            raise KeyboardInterrupt
        self.first = now
        self.say(f"\nstopping (heaters off)... press Ctrl-C again within {SECOND_PRESS_S:g} s "
                 "to stop at once")
        self.stop.set("interrupted by Ctrl-C")

    def _term(self, signum: int, frame: Any) -> None:
        name = signal.Signals(signum).name
        self.received.append(name)
        if self.finished or self.stop.is_set():
            return
        self.say(f"\n{name}: stopping (heaters off)...")
        self.stop.set(GRACEFUL.get(name, f"terminated by {name}"))
