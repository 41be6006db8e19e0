"""Signals to a real ``smarig run`` against a board in another process: heaters off
(measured on the board) within 0.5 s of SIGHUP, SIGQUIT, SIGTERM and SIGINT, and
within one watchdog period (plus one sample) of SIGKILL; no hang past 5 s."""

from __future__ import annotations

import signal
import time

import pytest

from smarig.record import read_run

pytestmark = pytest.mark.slow  # two processes per case, a few seconds each

HEAT = ("--set", "controller.heat_start_s=0.3", "--set", "controller.heat_s=5",
        "--duration", "20")
WATCHDOG_S = 0.300  # configs/binary.yaml rig.watchdog_ms
SAMPLE_S = 0.050  # 20 Hz


def _heating_host(rig, name, settle_s=0.5):
    board = rig.board()
    host = rig.host(board, name, *HEAT)
    assert board.wait(board.heating_since, 20), host.stderr()
    time.sleep(settle_s)
    return board, host


@pytest.mark.parametrize("sig, reason", [
    (signal.SIGHUP, "SIGHUP"), (signal.SIGQUIT, "SIGQUIT"), (signal.SIGTERM, "SIGTERM"),
    (signal.SIGINT, "Ctrl-C"),
])
def test_signal_turns_the_heaters_off_within_half_a_second(rig, sig, reason):
    board, host = _heating_host(rig, f"s{sig}")
    t_sig = host.signal(sig)
    rc, t_exit = host.wait(5)
    assert board.wait(lambda: board.off_at(t_sig) is not None, 1)
    off = board.off_at(t_sig) - t_sig
    assert off < 0.5, f"heaters off {off:.3f} s after {reason}"
    assert rc == 130 and t_exit - t_sig < 5
    s = host.summary()
    assert s["status"] == "aborted" and reason in s["reason"] and s["duties_zeroed"] is True
    kinds = [e["kind"] for e in host.events()]
    assert kinds[-1] == "safe_stop"
    # the heater was really on before, and the record holds the heating
    run = read_run(host.out)
    assert run.wire("sma1", "duty_cmd").max() == 255
    # off by the host's commands, not by the device watchdog
    assert not [e for e in board.events("duties") if e["t"] > t_sig and e.get("wd")]


def test_repeated_signals_of_every_kind_still_end_in_one_safe_stop(rig):
    board, host = _heating_host(rig, "burst")
    t0 = time.monotonic()
    for sig in (signal.SIGINT, signal.SIGHUP, signal.SIGINT, signal.SIGTERM, signal.SIGQUIT,
                signal.SIGINT, signal.SIGINT):
        host.signal(sig)
        time.sleep(0.01)
    rc, _ = host.wait(5)
    assert board.off_at(t0) - t0 < 0.5
    # 130, or killed by a signal landing after the report, during interpreter
    # shutdown (Python restores the default handlers there): the run ended cleanly
    assert rc in (130, -signal.SIGINT, -signal.SIGTERM, -signal.SIGQUIT, -signal.SIGHUP)
    assert "status: aborted" in host.proc.stdout.read()
    s = host.summary()
    assert s["status"] == "aborted" and s["duties_zeroed"] is True


def test_sigkill_leaves_the_heater_to_the_watchdog_for_one_period_at_most(rig):
    board, host = _heating_host(rig, "kill", settle_s=1.5)  # rows reach the disk each second
    t_kill = host.signal(signal.SIGKILL)
    host.wait(5)
    assert board.wait(lambda: board.off_at(t_kill) is not None, 2)
    off = board.off_at(t_kill) - t_kill
    assert off <= WATCHDOG_S + SAMPLE_S + 0.05, f"heater on {off:.3f} s after SIGKILL"
    wd = [e for e in board.events("duties") if e["t"] > t_kill]
    assert wd and wd[0]["wd"] is True  # the watchdog did it
    assert not (host.out / "summary.json").exists()
    run = read_run(host.out)  # the record up to the last second before the kill is readable
    assert run.t.size > 10 and (run.wire("sma1", "duty_cmd") == 255).any()
