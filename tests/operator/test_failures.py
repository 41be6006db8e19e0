"""Bench failures, each provoked for real, each explained in one line with its fix.

Every test checks the message, a non-zero exit, and, wherever a port was open,
that the device received ``S`` then ``D`` with every duty 0.
"""

from __future__ import annotations

import json
import logging
import os
import re
import subprocess

import pytest
import serial
from cli_session import cli_env
from fakedev import PtyDevice

from _shared import BINARY, ROOT, smarig_argv
from smarig.cli import main
from smarig.protocol import HelloRequest, SetDuties, Stop
from smarig.record import read_run


def _run(capsys, port: str, out, *extra: str) -> tuple[int, str, str]:
    rc = main(["run", "binary", "--port", port, "--recipe", BINARY, "--out", str(out), *extra])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _summary(out) -> dict:
    return json.loads((out / "summary.json").read_text())


def test_missing_port_names_it_and_lists_the_ports(capsys, tmp_path):
    rc, out, err = _run(capsys, "/dev/ttyNOPE", tmp_path / "m", "--duration", "1")
    assert rc == 3
    assert "error: /dev/ttyNOPE: no such port; check the USB cable and the path, or run " \
           "`smarig ports` to list the serial ports" in err
    assert "/dev/ttyNOPE does not exist; serial ports present now (smarig ports):" in err
    listing = err.split("serial ports present now (smarig ports):", 1)[1]
    assert "PORT" in listing or "(no serial ports found)" in listing
    assert not (tmp_path / "m").exists()  # the port never opened: no run directory left


def test_held_port_is_reported_busy(capsys, tmp_path):
    with PtyDevice() as dev:
        holder = serial.Serial(dev.path, exclusive=True)  # "another program" holds it
        try:
            rc, out, err = _run(capsys, dev.path, tmp_path / "h", "--duration", "1")
        finally:
            holder.close()
        assert rc == 3
        assert f"error: {dev.path}: port busy; another program has it open" in err
        assert "close it and retry" in err
        assert "smarig ports" not in err.split("close it and retry", 1)[1]  # right port: no table
        assert dev.commands == []  # never opened: nothing sent, nothing heated


def _drop_dac_caps() -> None:
    """In the child, before exec: lose CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH, so even
    root gets "permission denied" on a device whose mode forbids it (as a user outside
    the dialout group does)."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
        if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
            os._exit(97)


def test_permission_denied_names_the_group_fix(tmp_path):
    with PtyDevice() as dev:
        os.chmod(dev.path, 0o000)  # as /dev/ttyACM0 (root:dialout 0660) is to an outsider
        p = subprocess.run(
            smarig_argv("run", "binary", "--port", dev.path, "--recipe", BINARY,
                        "--out", str(tmp_path / "p"), "--duration", "1"),
            env=cli_env(), cwd=ROOT, capture_output=True, text=True, timeout=60,
            preexec_fn=_drop_dac_caps if os.geteuid() == 0 else None,
        )
        if p.returncode == 97:
            pytest.skip("cannot drop CAP_DAC_OVERRIDE here (no CAP_SETPCAP)")
        assert dev.commands == []
    assert p.returncode == 3, p.stderr
    assert f"error: {dev.path}: permission denied; add your user to the dialout group " \
           "(sudo usermod -aG dialout $USER), then log out and in again" in p.stderr


def test_wrong_protocol_version_from_the_hello(capsys, tmp_path):
    with PtyDevice(protocol_version=99) as dev:
        rc, out, err = _run(capsys, dev.path, tmp_path / "w", "--duration", "6")
        assert dev.wait_for(lambda: dev.zeroed_after(), 3)
    assert rc == 3
    line = err.splitlines()[0]
    assert line.startswith(f"error: {dev.path}: firmware smarig-sim ")
    assert "speaks protocol 99, this smarig" in line and "speaks 1" in line
    assert "flash firmware/arduino_mega (make -C firmware/arduino_mega upload MONITOR_PORT=" in line
    assert dev.zeroed_after()
    meta_hello = read_run(tmp_path / "w").meta["hello"]
    assert meta_hello["protocol_version"] == 99  # the reply is kept for the record


def test_no_hello_at_all(capsys, tmp_path):
    with PtyDevice(answer_hello=False) as dev:
        rc, out, err = _run(capsys, dev.path, tmp_path / "n", "--duration", "6")
        assert dev.wait_for(lambda: dev.zeroed_after(), 3)
    assert rc == 3
    assert f"error: {dev.path}: no hello reply and no frames: is this a smarig rig " \
           "(firmware flashed, right port, 115200 baud)?" in err
    assert "is it the right port? serial ports present now (smarig ports):" in err
    # rig.protocol auto: first only the legacy-safe 0,0,0 (no terminator), then, the
    # board staying silent 1.5 s, H (asked again every 0.5 s until the 2 s are up)
    assert len(dev.sent(HelloRequest)) >= 1
    assert [r.replace(b"0,0,0", b"") for r in dev.rejected] == [b""]


def test_board_reset_mid_run(capsys, tmp_path):
    with PtyDevice(reset_at_s=1.0) as dev:
        rc, out, err = _run(capsys, dev.path, tmp_path / "r", "--duration", "20",
                            "--set", "controller.heat_start_s=0.2")
        assert dev.wait_for(lambda: dev.zeroed_after(0.9), 3)
    assert rc == 1
    s = _summary(tmp_path / "r")
    assert s["status"] == "failed"
    assert s["reason"].startswith(f"{dev.path}: board reset mid-run (")
    assert "check the supply and the USB cable, then start a new run" in s["reason"]
    assert f"status: failed ({dev.path}: board reset mid-run" in out
    run = read_run(tmp_path / "r")
    assert 0.8 <= run.t[-1] <= 1.3  # frames up to the reset are kept
    assert dev.zeroed_after(0.9)


def test_frames_stop_arriving(capsys, tmp_path):
    with PtyDevice(silent_at_s=1.0) as dev:
        rc, out, err = _run(capsys, dev.path, tmp_path / "s", "--duration", "20",
                            "--set", "interlocks.silence_timeout_s=0.6")
        assert dev.wait_for(lambda: dev.zeroed_after(1.0), 3)
    assert rc == 1
    s = _summary(tmp_path / "s")
    assert s["status"] == "failed" and s["duties_zeroed"] is True
    # the poll blocks up to 0.25 s, so the silence is noticed 0.6..0.9 s after the last frame
    assert re.search(r"^/dev/pts/\d+: no frames for 0\.[6-9] s \(interlocks\.silence_timeout_s "
                     r"= 0\.6\)", s["reason"]), s["reason"]
    assert 0.8 <= read_run(tmp_path / "s").t[-1] <= 1.3
    assert "device stopped sending; check the USB cable and that the board is powered" in s["reason"]
    assert dev.zeroed_after(1.0)


def test_sim_port_vanishing(capsys, caplog, tmp_path):
    caplog.set_level(logging.WARNING)
    rc, out, err = _run(capsys, "sim://?vanish_s=5", tmp_path / "v")
    assert rc == 1
    s = _summary(tmp_path / "v")
    assert s["status"] == "failed"
    assert s["reason"].startswith("port sim://?vanish_s=5&wires=sma1 vanished: ")
    assert s["reason"].endswith("check the USB cable and the board's power")
    assert f"status: failed ({s['reason']})" in out
    run = read_run(tmp_path / "v")
    # frames kept: all from the first after the hello (the first one, which told
    # rig.protocol auto that this is the smarig firmware, goes before the hello)
    assert len(run.t) == 99 and run.t[-1] == pytest.approx(4.90)
    # heaters-off was attempted on the dead port, and the operator is told it failed
    attempts = [r for r in caplog.records if "could not command duties 0" in r.getMessage()]
    assert len(attempts) == 2  # S and D,0
    assert s["duties_zeroed"] is False
    assert "warning: could not command the heaters off; the firmware watchdog zeroes them" in err


def _two_wire_run(capsys, tmp_path):
    with PtyDevice(wires=("sma1",)) as dev:
        rc, out, err = _run(capsys, dev.path, tmp_path / "c", "--duration", "6", "--set",
                            "rig.wires=[{name: sma1, preset: sma1}, {name: sma2, preset: sma2}]")
        dev.wait_for(lambda: dev.sent(Stop) and (dev.rejected or dev.zeroed_after()), 3)
    return rc, err, dev


def test_too_few_wire_channels(capsys, tmp_path):
    rc, err, dev = _two_wire_run(capsys, tmp_path)
    assert rc == 3
    assert f"error: {dev.path}: the device has 1 wire channel(s), the recipe names 2 (sma1, sma2)" in err
    assert dev.sent(Stop)  # S: every duty 0 on the board
    assert not any(any(d.duties) for d in dev.sent(SetDuties))  # nothing was heated


def test_too_few_wire_channels_still_gets_a_valid_duties_zero(capsys, tmp_path):
    rc, err, dev = _two_wire_run(capsys, tmp_path)
    # the only line rejected is auto-detection's 0,0,0 probes (this fake board is silent
    # until asked for the hello): no malformed D
    assert [r.replace(b"0,0,0", b"") for r in dev.rejected] == [b""] and dev.zeroed_after()


def test_a_real_port_run_warns_about_hold_duties_measured_on_the_simulator(capsys, tmp_path):
    # configs/prfc.yaml includes the simulated wires' rig fragment; on a real port the
    # operator is told before anything heats (here the port is missing, so nothing does).
    prfc = str(ROOT / "configs" / "prfc.yaml")
    rc = main(["run", "prfc", "--port", "/dev/ttyNOPE", "--recipe", prfc, "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert rc == 3
    assert ("warning: the rig fragment's sections of sma1, sma2 were commissioned on "
            "sim://") in err
    assert "first_duty_per_wire is set" not in err  # the fragment's, not typed in the recipe
    assert main(["run", "prfc", "--port", "sim://", "--recipe", prfc, "--out", str(tmp_path / "s"),
                 "--duration", "1", "--quiet"]) == 0
    assert "commissioned on" not in capsys.readouterr().err  # the simulator's own wires
    rc = main(["run", "prfc", "--port", "/dev/ttyNOPE", "--recipe", prfc, "--out", str(tmp_path / "n"),
               "--set", "controller.hold.first_duty_per_wire={sma1: 20}"])
    assert ("warning: controller.hold.first_duty_per_wire is set (sma1 20 counts): holds start "
            "from these duties instead of learning them") in capsys.readouterr().err


def test_run_prints_the_recipe_warnings_validate_prints(capsys, tmp_path):
    rc = main(["run", "prdfc", "--port", "sim://", "--recipe", str(ROOT / "configs" / "prdfc_step.yaml"),
               "--out", str(tmp_path / "r"), "--quiet", "--duration", "8",
               "--set", "controller.reference.level_mm=2.5",
               # a short reference, so the run stays short (duration_s >= its end + cool_s)
               "--set", "controller.reference.duration_s=1", "--set", "controller.cool_s=1"])
    assert rc == 0
    assert re.search(r"warning: reference peaks at 2.500 mm, .* sma2 \(last\) is asked for",
                     capsys.readouterr().err)
