"""Ctrl-C at the bench: first press graceful, second press within 3 s at once; heaters
off either way. The CLI runs as a subprocess against a fake board on a pty, which
records every command it receives."""

from __future__ import annotations

import json
import signal
import subprocess
import time

import pytest
from cli_session import cli_env
from fakedev import PtyDevice

from _shared import BINARY, ROOT, smarig_argv
from smarig.protocol import HelloRequest, SetDuties, Stop
from smarig.record import read_run


def _start(dev: PtyDevice, out, tmp_path, *extra: str) -> tuple[subprocess.Popen, object]:
    err = open(tmp_path / "stderr.txt", "w")
    p = subprocess.Popen(
        smarig_argv("run", "binary", "--port", dev.path, "--recipe", BINARY, "--out", str(out),
                    "--duration", "30", *extra),
        env=cli_env(), cwd=ROOT, stdout=subprocess.PIPE, stderr=err, text=True,
    )
    return p, err


def _heating(dev: PtyDevice) -> bool:
    return any(d.duties[0] == 255 for d in dev.sent(SetDuties))


@pytest.mark.slow
def test_first_ctrl_c_stops_gracefully_with_heaters_off(tmp_path):
    out = tmp_path / "g"
    with PtyDevice() as dev:
        p, err = _start(dev, out, tmp_path, "--set", "controller.heat_start_s=0.3",
                        "--set", "controller.heat_s=20",
                        "--set", "interlocks.max_full_power_s=30")
        try:
            assert dev.wait_for(lambda: _heating(dev), 15), "the run never started heating"
            time.sleep(0.3)
            t_int = dev._now()
            p.send_signal(signal.SIGINT)
            rc = p.wait(timeout=5)
            stdout = p.stdout.read()
        finally:
            p.kill()
            err.close()
        assert dev.wait_for(lambda: dev.zeroed_after(t_int), 2)
        after = [c for t, c in dev.commands if t >= t_int]
        assert dev.fw.duties == [0]  # the board's heater really is off
    assert rc == 130
    i_stop = next(i for i, c in enumerate(after) if isinstance(c, Stop))
    assert all(not any(c.duties) for c in after[i_stop:] if isinstance(c, SetDuties))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "aborted" and summary["reason"] == "interrupted by Ctrl-C"
    assert summary["duties_zeroed"] is True
    run = read_run(out)  # the record is closed and readable
    assert len(run.t) >= 10 and run.wire("sma1", "duty_cmd").max() == 255
    stderr = (tmp_path / "stderr.txt").read_text()
    assert "stopping (heaters off)... press Ctrl-C again within 3 s to stop at once" in stderr
    assert "status: aborted (interrupted by Ctrl-C)" in stdout


def test_ctrl_c_during_the_hello_wait_aborts_at_once_with_heaters_off(tmp_path):
    # A board that never answers the hello keeps the runner in its 2 s hello wait;
    # the wait watches the stop flag, so one press ends the run there (aborted,
    # exit 130) instead of running out into "no hello" (failed, exit 3).
    # On a loaded machine this process can be starved past the host's 2 s wait
    # between seeing the hello request and pressing: such a try did not test the
    # wait, so it is made again (at most three tries), judged by the board's clock.
    for attempt in range(3):
        out = tmp_path / f"h{attempt}"
        with PtyDevice(answer_hello=False) as dev:
            p, err = _start(dev, out, tmp_path)
            try:
                assert dev.wait_for(lambda: dev.sent(HelloRequest), 15)
                t_req = next(t for t, c in dev.commands if isinstance(c, HelloRequest))
                t_press = time.monotonic()
                late = dev._now() - t_req
                p.send_signal(signal.SIGINT)
                rc = p.wait(timeout=5)
                t_exit = time.monotonic()
                stdout = p.stdout.read()
            finally:
                p.kill()
                err.close()
            if late > 1.0:
                continue  # pressed too late to be inside the wait: try again
            assert dev.wait_for(lambda: dev.zeroed_after(), 2)
        break
    else:
        pytest.skip("the machine was too loaded to press inside the 2 s hello wait in 3 tries")
    assert rc == 130
    assert t_exit - t_press < 1.5, t_exit - t_press
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "aborted" and summary["reason"] == "interrupted by Ctrl-C"
    assert summary["duties_zeroed"] is True
    assert "status: aborted (interrupted by Ctrl-C)" in stdout


def test_a_burst_of_presses_while_heating_still_ends_with_heaters_off(tmp_path):
    out = tmp_path / "b"
    with PtyDevice() as dev:
        p, err = _start(dev, out, tmp_path, "--set", "controller.heat_start_s=0.2",
                        "--set", "controller.heat_s=20",
                        "--set", "interlocks.max_full_power_s=30")
        try:
            assert dev.wait_for(lambda: _heating(dev), 15)
            t_int = dev._now()
            for _ in range(4):
                p.send_signal(signal.SIGINT)
                time.sleep(0.02)
            rc = p.wait(timeout=5)
        finally:
            p.kill()
            err.close()
        assert dev.wait_for(lambda: dev.zeroed_after(t_int), 2)
        assert dev.fw.duties == [0]
    # 130, or killed by a press landing during interpreter shutdown (-2, which a shell
    # also reports as 130); the run itself ended cleanly either way:
    assert rc in (130, -signal.SIGINT)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "aborted" and summary["duties_zeroed"] is True
    assert read_run(out).t.size > 0


def test_signal_handler_state_machine(capsys):
    """The handler's decisions, driven directly (no real signal, no timing)."""
    from smarig.cli.cmd_run import _GuardedLink, _Signals
    from smarig.runner import StopFlag

    stop = StopFlag()
    sig = _Signals(stop)
    sig._int(signal.SIGINT, None)
    assert stop.is_set() and stop.reason == "interrupted by Ctrl-C"
    try:
        sig._int(signal.SIGINT, None)
    except KeyboardInterrupt:
        pass
    else:
        raise AssertionError("second press within 3 s must stop at once")
    sig._int(signal.SIGINT, None)  # a third press must not interrupt the heaters-off commands
    assert "already stopping" in capsys.readouterr().err

    # once the runner's safe stop has sent S, even a "second" press is ignored
    sent = []

    class Link:
        def poll(self):
            return []

        def send(self, cmd):
            sent.append(cmd)

    sig2 = _Signals(StopFlag())
    link = _GuardedLink(Link(), sig2)
    link.send(SetDuties((255,)))
    assert not sig2.safe_stop_begun
    sig2._int(signal.SIGINT, None)
    link.send(Stop())
    assert sig2.safe_stop_begun
    sig2._int(signal.SIGINT, None)  # no KeyboardInterrupt
    link.send(SetDuties((0,)))
    assert sent == [SetDuties((255,)), Stop(), SetDuties((0,))]

    # after the run, presses right after the last one are swallowed
    sig2.finished = True
    sig2._int(signal.SIGINT, None)


def test_a_press_after_the_record_closed_stops_waiting_for_the_views():
    from smarig.cli.cmd_run import _Signals, _StartWatch
    from smarig.runner import StopFlag

    sig = _Signals(StopFlag())
    watch = _StartWatch(sig)
    watch.on_start({})
    sig.safe_stop_begun = True
    sig._int(signal.SIGINT, None)  # during the safe stop: ignored
    watch.on_end({"status": "aborted"})  # record closed, heaters off
    try:
        sig._int(signal.SIGINT, None)
    except KeyboardInterrupt:
        pass
    else:
        raise AssertionError("once the record is closed a press must not wait for the views")
