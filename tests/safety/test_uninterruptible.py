"""A second Ctrl-C at every line of the end of a run cannot skip the safe stop.

The signal handler is driven from a line tracer: after a first press in the
middle of the loop, a second press (which raises the one KeyboardInterrupt
"stop at once") is injected at each line event of the runner, the writer and
the transport from there to the end of ``Runner.run``, one position per run.
Every run must return (no KeyboardInterrupt escapes), send ``S`` then
``D,0``, and leave summary.json.
"""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import pytest

import smarig.record.writer as writer_mod
import smarig.runner.loop as loop_mod
import smarig.runner.signals as signals_mod
import smarig.transport as transport_mod
from _shared import ROOT
from smarig.protocol import SetDuties, Stop
from smarig.recipe import load_recipe
from smarig.runner import Runner, StopFlag
from smarig.runner.signals import RunSignals
from smarig.transport import open_link

FILES = {m.__file__ for m in (loop_mod, writer_mod, transport_mod, signals_mod)}


class _Recording:
    def __init__(self, link):
        self._link = link
        self.sent = []

    def send(self, cmd):
        self.sent.append(cmd)
        self._link.send(cmd)

    def __getattr__(self, name):
        return getattr(self._link, name)


def _run(tmp: Path, presses: tuple[int, ...]) -> tuple[int, object, list, Path]:
    loaded = load_recipe(ROOT / "configs" / "binary.yaml", mode="binary",
                         overrides=["controller.heat_start_s=0.1"])
    links: list[_Recording] = []

    def opener(url, **kw):
        links.append(_Recording(open_link(url, **kw)))
        return links[-1]

    stop = StopFlag()
    sig = RunSignals(stop, quiet=True)
    out = tmp / f"r{presses[-1]}"
    runner = Runner(loaded, "sim://?seed=1&settle_s=0&noise=0", out, duration_s=0.4, stop=stop, open_link=opener,
                    signals=sig, command_line=["test"])
    count = 0

    def local(frame, event, arg):
        nonlocal count
        if event == "line":
            count += 1
            if count in presses:
                sig._int(signal.SIGINT, None)  # raises KeyboardInterrupt on the second press
        return local

    def tracer(frame, event, arg):
        return local if frame.f_code.co_filename in FILES else None

    sys.settrace(tracer)
    try:
        res = runner.run()
    finally:
        sys.settrace(None)
    return count, res, links[0].sent if links else [], out


@pytest.mark.slow
def test_a_second_press_anywhere_in_the_end_of_the_run_cannot_skip_the_safe_stop(tmp_path):
    total, res, _, _ = _run(tmp_path, (10**9,))  # count the line events of a whole run
    assert res.status == "success"
    first = total // 2  # in the loop, heating (heat_start_s 0.1 of 0.4 s)
    checked = 0
    for second in range(first + 1, total + 50):
        n, res, sent, out = _run(tmp_path, (first, second))
        assert res.status == "aborted", (second, res.reason)
        i = next(i for i, c in enumerate(sent) if isinstance(c, Stop))
        assert any(isinstance(c, SetDuties) and not any(c.duties) for c in sent[i + 1:]), second
        summary = json.loads((out / "summary.json").read_text())
        assert summary["duties_zeroed"] is True and summary["status"] == "aborted"
        checked += 1
        if second > n:  # past the last line of this run: every position was covered
            break
    assert checked > 100  # the end of a run is a few hundred line events


def test_a_runner_inside_a_program_puts_the_signal_handlers_back(tmp_path):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP,
                                               signal.SIGQUIT)}
    loaded = load_recipe(ROOT / "configs" / "binary.yaml", mode="binary")
    seen = {}

    class Peek:
        def on_start(self, info):
            seen.update({s: signal.getsignal(s) for s in before})
            signal.raise_signal(signal.SIGHUP)  # handled: a graceful stop

        def on_frame(self, snap):
            pass

        def on_end(self, summary):
            pass

    res = Runner(loaded, "sim://?settle_s=0", tmp_path / "p", duration_s=5, observer=Peek(),
                 command_line=["test"]).run()
    assert res.status == "aborted" and "SIGHUP" in res.reason
    assert all(seen[s] != before[s] for s in before)  # ours during the run
    assert {s: signal.getsignal(s) for s in before} == before  # and back after it
