"""Ctrl-C during commissioning: heaters off, finished pulses kept, the next run continues."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _shared import ROOT
from smarig.commission import Commissioner, Interrupted
from smarig.recipe import load_recipe
from smarig.record import read_run
from smarig.runner import StopFlag

pytestmark = pytest.mark.slow


class _StopAt:
    """Observer of one run: sets the stop flag once the device clock passes t_s."""

    def __init__(self, stop: StopFlag, label: str, at: dict[str, float]) -> None:
        # labels read "sma2 pulse 3 of ~4 (3 s)": the estimated count depends on the budget
        self.stop, self.t = stop, at.get(label.split(" of ")[0])

    def on_start(self, info):
        pass

    def on_frame(self, snap):
        if self.t is not None and snap.t_s >= self.t and not self.stop.is_set():
            self.stop.set("interrupted by Ctrl-C")

    def on_end(self, summary):
        pass


def test_an_interrupted_pulse_leaves_the_heaters_off_and_the_next_run_continues(tmp_path):
    rig = load_recipe(ROOT / "configs" / "prfc.yaml")
    stop = StopFlag()
    # stop pulse 3 of sma2 (1.5, 3, then 2.5 s) while it heats (its heating runs from 5 s)
    at = {"sma2 pulse 3": 6.0}
    lines: list[str] = []
    c = Commissioner("sim://", rig, ["sma2"], tmp_path / "work", tmp_path / "rig.yaml",
                     stop=stop, progress=lines.append,
                     observer_factory=lambda label: _StopAt(stop, label, at))
    with pytest.raises(Interrupted, match="heaters off, finished runs kept"):
        c.run()
    work = tmp_path / "work" / "sma2"
    done = sorted(p.name for p in work.iterdir())
    assert done == ["pulse-01.5s", "pulse-02.5s", "pulse-03.0s"]
    aborted = read_run(work / "pulse-02.5s")
    assert aborted.summary["status"] == "aborted"
    assert aborted.summary["duties_zeroed"] is True  # ... and the heaters commanded off
    assert aborted.col("sma2_duty_cmd")[-1] == 255  # stopped while heating ...
    assert not (tmp_path / "rig.yaml").exists()
    kept = {p: (work / p / "frames.csv").stat().st_mtime_ns for p in ("pulse-01.5s", "pulse-03.0s")}

    c2 = Commissioner("sim://", rig, ["sma2"], tmp_path / "work", tmp_path / "rig.yaml",
                      progress=lines.append)
    res = c2.run()
    assert (work / "pulse-02.5s-aborted-1").exists()  # the partial record is kept aside
    assert read_run(work / "pulse-02.5s").summary["status"] == "success"
    for p, mtime in kept.items():  # the finished pulses were read back, not repeated
        assert (work / p / "frames.csv").stat().st_mtime_ns == mtime
    assert res.new_device_s < res.device_s
    assert (tmp_path / "rig.yaml").exists()


def test_an_interrupted_hold_check_is_run_again_and_the_pulses_are_reused(tmp_path):
    rig = load_recipe(ROOT / "configs" / "prfc.yaml")
    stop = StopFlag()
    # sma2's last ladder pulse (4 s) runs on into its hold scan and check: stopped
    # during the check's first hold (on sim:// the scan ends near 149 s, the first check
    # holds from about 165 s)
    at = {"sma2 pulse 4": 167.0}
    lines: list[str] = []
    c = Commissioner("sim://", rig, ["sma2"], tmp_path / "work", tmp_path / "rig.yaml",
                     stop=stop, progress=lines.append,
                     observer_factory=lambda label: _StopAt(stop, label, at))
    with pytest.raises(Interrupted, match="heaters off, finished runs kept"):
        c.run()
    work = tmp_path / "work" / "sma2"
    aborted = read_run(work / "pulse-04.0s")
    assert aborted.summary["status"] == "aborted" and aborted.summary["duties_zeroed"] is True
    states = list(aborted.col("sma2_state"))
    assert states[-1] == "check" and aborted.col("sma2_duty_cmd")[-1] > 0  # stopped holding
    assert [e["kind"] for e in aborted.events].count("hold_check") == 0
    pulses = sorted(p for p in work.glob("pulse-*") if p.name != "pulse-04.0s")
    kept = {p: (p / "frames.csv").stat().st_mtime_ns for p in pulses}

    c2 = Commissioner("sim://", rig, ["sma2"], tmp_path / "work", tmp_path / "rig.yaml",
                      progress=lines.append)
    res = c2.run()
    assert (work / "pulse-04.0s-aborted-1").exists()
    hold = read_run(work / "pulse-04.0s")
    assert hold.summary["status"] == "success"
    assert [e["kind"] for e in hold.events].count("hold_check") >= 1
    for p, mtime in kept.items():  # no pulse repeated
        assert (p / "frames.csv").stat().st_mtime_ns == mtime
    assert res.new_device_s == pytest.approx(float(hold.summary["duration_s"]) + 0.8, abs=3.0)
    sec = res.wires[0].section
    assert sec["hold_duty"] >= sec["provenance"]["scan_duty"]
    assert sec["provenance"]["hold_checks"][-1].split(": ")[1].startswith("held")


def test_ctrl_c_on_the_command_line_exits_130_with_the_heaters_off(tmp_path):
    # paced to the wall clock so the signal lands inside the first pulse's heating
    port = "sim://?realtime=1"
    cmd = [sys.executable, "-m", "smarig", "commission", "--port", port, "--wires", "sma1",
           "--out", str(tmp_path / "rig.yaml"), "--work", str(tmp_path / "work"),
           "--set", "rig.wires=[{name: sma1, preset: sma1}, {name: sma2, preset: sma2}]"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    pulse = tmp_path / "work" / "sma1" / "pulse-02.0s"  # a third of its 5.85 s budget
    t0 = time.monotonic()
    while not (pulse / "frames.csv").exists() and time.monotonic() - t0 < 30:
        time.sleep(0.1)
    time.sleep(5.5)  # into the heating (from 5 s to 7 s of device time)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, (out, err)
    assert "heaters off" in err and "continue" in err
    run = read_run(pulse)
    assert run.summary["status"] == "aborted"
    assert run.summary["duties_zeroed"] is True
    assert Path(pulse).exists()
