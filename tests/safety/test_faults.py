"""Faults of the board and the link, each provoked on a board in its own process: the
host ends (within 5 s of the fault, without SIGKILL) with the heaters off on the
board, a status that says what happened, and a record that does not claim more."""

from __future__ import annotations

import signal
import time

import pytest

from smarig.record import read_run

pytestmark = pytest.mark.slow  # two processes per case, a few seconds each

HEAT = ("--set", "controller.heat_start_s=0.3", "--set", "controller.heat_s=5",
        "--duration", "20")
WATCHDOG_S = 0.300
SAMPLE_S = 0.050


def _heating(rig, name, *board_args, extra=HEAT):
    board = rig.board(*board_args)
    host = rig.host(board, name, *extra)
    assert board.wait(board.heating_since, 20), host.stderr()
    time.sleep(0.3)
    return board, host


def test_a_port_that_stops_accepting_writes_fails_the_run_and_the_signals_still_work(rig):
    board, host = _heating(rig, "stall")
    t_fault = board.fault("stall")
    time.sleep(0.1)
    for _ in range(3):
        host.signal(signal.SIGINT)
        time.sleep(0.05)
    host.signal(signal.SIGTERM)
    rc, t_exit = host.wait(5)
    assert t_exit - t_fault < 5
    # the board never hears from the host again: its watchdog zeroes the heater
    off = board.off_at(t_fault) - t_fault
    assert off <= WATCHDOG_S + SAMPLE_S + 0.05
    s = host.summary()
    assert s["status"] in ("failed", "aborted") and rc in (1, 130)
    assert s["duties_zeroed"] is False  # it could not: the record says so
    assert [e["kind"] for e in host.events()][-1] == "safe_stop"


def test_a_stall_alone_is_a_failed_run_naming_the_write_timeout(rig):
    board, host = _heating(rig, "stall2")
    t_fault = board.fault("stall")
    rc, t_exit = host.wait(5)
    assert t_exit - t_fault < 5 and rc == 1
    s = host.summary()
    assert s["status"] == "failed" and "stopped accepting data" in s["reason"], s["reason"]
    assert "could not command the heaters off" in host.stderr()


def test_valid_non_frame_lines_do_not_keep_the_silence_interlock_quiet(rig):
    board, host = _heating(rig, "spam")
    t_fault = board.fault("spam")
    rc, t_exit = host.wait(5)
    assert rc == 1 and t_exit - t_fault < 5  # silence_timeout_s = 2, then the exit
    s = host.summary()
    assert s["status"] == "failed" and "no frames for" in s["reason"]
    assert board.off_at(t_fault) - t_fault < 2.0 + 0.5
    assert s["duties_zeroed"] is True


def test_a_frozen_device_clock_is_a_fault(rig):
    board, host = _heating(rig, "freeze")
    t_fault = board.fault("freeze")
    rc, t_exit = host.wait(5)
    assert rc == 1 and t_exit - t_fault < 5
    s = host.summary()
    assert s["status"] == "failed" and "device clock frozen" in s["reason"], s["reason"]
    assert board.off_at(t_fault) - t_fault < 0.5
    run = read_run(host.out)
    assert run.t.max() < 2.0  # no row claims time the clock did not give


def test_a_jumping_device_clock_is_a_fault(rig):
    board, host = _heating(rig, "jump")
    t_fault = board.fault("jump 5000")
    rc, _ = host.wait(5)
    s = host.summary()
    assert rc == 1 and "device clock jumped" in s["reason"], s["reason"]
    assert board.off_at(t_fault) - t_fault < 0.5


def test_t_ms_is_unwrapped_past_2_to_the_32(rig):
    board = rig.board("--wrap-in-ms", "1500")  # t_ms wraps 1.5 s after the host's hello
    host = rig.host(board, "wrap", "--duration", "3", "--set", "controller.heat_start_s=0.5",
                    "--set", "controller.heat_s=1")
    rc, _ = host.wait(60)  # includes the host's start (imports: seconds on a loaded machine)
    assert rc == 0, host.stderr()
    run = read_run(host.out)
    dev = run.col("device_ms")
    assert dev.min() < 1000 and dev.max() > 2**32 - 1000  # the wrap is in the record
    dt = run.t[1:] - run.t[:-1]
    assert dt.min() > 0.03 and dt.max() < 0.08  # continuous through the wrap
    assert 2.9 <= run.t[-1] <= 3.1


def test_a_host_stopped_for_a_second_ends_degraded_not_plain_success(rig):
    board, host = _heating(rig, "ctrlz", extra=("--set", "controller.heat_start_s=0.3",
                                                "--set", "controller.heat_s=2",
                                                "--duration", "4"))
    host.signal(signal.SIGSTOP)
    time.sleep(1.0)
    host.signal(signal.SIGCONT)
    rc, _ = host.wait(60)  # includes the host's start (imports: seconds on a loaded machine)
    s = host.summary()
    assert rc == 0 and s["status"] == "success"
    assert s["degraded"] is True and s["watchdog_trips"] >= 1
    assert any("watchdog" in r for r in s["degraded_reasons"])
    assert any("stalled" in r for r in s["degraded_reasons"])
    assert "watchdog" in [e["kind"] for e in host.events()]
    assert "degraded:" in host.proc.stdout.read()


def test_a_clean_run_on_the_pty_board_is_not_degraded(rig):
    board = rig.board()
    host = rig.host(board, "clean", "--duration", "2", "--set", "controller.heat_start_s=0.5",
                    "--set", "controller.heat_s=1")
    rc, _ = host.wait(60)  # includes the host's start (imports: seconds on a loaded machine)
    s = host.summary()
    assert rc == 0 and s["degraded"] is False and s["degraded_reasons"] == []
    assert s["watchdog_trips"] == 0
    assert s["heat_budget"]["sma1"]["peak_estimate_c"] < 120
