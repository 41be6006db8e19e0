"""The run loop end to end on sim://, and its exit paths."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from _shared import ROOT
from smarig.cli import main
from smarig.protocol import SetDuties, Stop
from smarig.recipe import load_recipe
from smarig.record import read_run
from smarig.runner import Runner
from smarig.runner.loop import complete_sim_url

BINARY = str(ROOT / "configs/binary.yaml")
INTERLOCK = str(ROOT / "tests/data/interlock_profile.yaml")  # trips max_full_power_s on purpose


@pytest.fixture(scope="module")
def binary_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "binary"
    rc = main(["run", "binary", "--port", "sim://?seed=3", "--recipe", BINARY, "--out", str(out), "--quiet"])
    return rc, read_run(out)


def test_binary_run_end_to_end(binary_run):
    rc, run = binary_run
    assert rc == 0
    assert run.summary["status"] == "success" and run.summary["duties_zeroed"]
    assert run.summary["frames"] == 1801 and run.summary["bad_frames"] == 0
    t = run.t
    assert np.allclose(np.diff(t), 0.05)
    duty = run.wire("sma1", "duty_cmd")
    on = t[duty > 0]
    assert on[0] == pytest.approx(5.0) and on[-1] == pytest.approx(9.95)
    assert set(np.unique(duty)) == {0, 255}
    # the applied duty (echoed by the device) follows the command one frame later
    applied = run.wire("sma1", "duty")
    assert np.array_equal(applied[1:], duty[:-1])
    r = run.wire("sma1", "r_ohm")
    assert 1.35 < np.nanmin(r) and np.nanmax(r) < 1.65
    assert run.col("disp_mm").max() > 0.5  # the wire contracted
    kinds = [(e["kind"], e["t_s"]) for e in run.events]
    assert kinds == [("heat_on", 5.0), ("heat_off", 10.0), ("safe_stop", 90.0)]  # the recipe runs 90 s
    assert run.meta["hello"]["protocol_version"] == 1
    assert run.meta["recipe"]["controller"]["heat_s"] == 5
    assert run.meta["port"].startswith("sim://") and "wires=sma1" in run.meta["port"]


def test_complete_sim_url_fills_presets_and_keeps_explicit():
    loaded = load_recipe(BINARY)
    assert complete_sim_url("sim://", loaded) == "sim://?wires=sma1"
    assert complete_sim_url("sim://?wires=sma2&seed=2", loaded) == "sim://?wires=sma2&seed=2"
    assert complete_sim_url("/dev/ttyACM0", loaded) == "/dev/ttyACM0"


def test_port_vanishing_mid_run_fails_and_keeps_frames(tmp_path):
    out = tmp_path / "v"
    rc = main(["run", "binary", "--port", "sim://?vanish_s=7", "--recipe", BINARY, "--out", str(out), "--quiet"])
    run = read_run(out)
    assert rc == 1
    assert run.summary["status"] == "failed"
    assert "vanished" in run.summary["reason"]
    assert 130 <= len(run.t) <= 141  # 7 s at 20 Hz, nothing lost
    assert run.t[-1] == pytest.approx(7.0, abs=0.1)


def test_interlock_trips_and_stops_heating(tmp_path):
    out = tmp_path / "i"
    rc = main(["run", "profile", "--port", "sim://", "--recipe", INTERLOCK, "--out", str(out),
               "--quiet"])
    run = read_run(out)
    assert rc == 1
    assert run.summary["interlock"] == "interlock max_full_power"
    assert "sma1" in run.summary["reason"] and "3 s" in run.summary["reason"]
    assert run.t[-1] == pytest.approx(8.05, abs=0.1)
    assert any(e["kind"] == "interlock" for e in run.events)


def test_broken_recipe_exits_2_and_opens_nothing(tmp_path, capsys):
    out = tmp_path / "b"
    rc = main(["run", "binary", "--port", "sim://", "--recipe", BINARY, "--out", str(out),
               "--set", "controller.heat_s=fast"])
    assert rc == 2 and not out.exists()
    assert "controller.heat_s (from --set)" in capsys.readouterr().err


class RecordingLink:
    """A link that records what the runner sends and fails after some frames."""

    def __init__(self, real, fail_after=None):
        self.real = real
        self.sent = []
        self.fail_after = fail_after
        self.polls = 0

    def __getattr__(self, name):
        return getattr(self.real, name)

    def send(self, cmd):
        self.sent.append(cmd)
        self.real.send(cmd)

    def poll(self):
        self.polls += 1
        if self.fail_after is not None and self.polls > self.fail_after:
            raise RuntimeError("simulated bug in the loop")
        return self.real.poll()


def test_every_exit_path_commands_duties_zero(tmp_path):
    from smarig.transport import open_link

    links = []

    def opener(url, **kw):
        link = RecordingLink(open_link(url, **kw), fail_after=150)
        links.append(link)
        return link

    loaded = load_recipe(BINARY)
    res = Runner(loaded, "sim://", tmp_path / "x", open_link=opener).run()
    assert res.status == "failed" and "simulated bug" in res.reason
    sent = links[0].sent
    assert isinstance(sent[-2], Stop) and sent[-1] == SetDuties((0,))
    assert any(isinstance(c, SetDuties) and c.duties[0] == 255 for c in sent)  # it was heating


@pytest.mark.slow
def test_sigkill_mid_run_leaves_readable_frames(tmp_path):
    out = tmp_path / "k"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    p = subprocess.Popen(
        [sys.executable, "-m", "smarig", "run", "binary", "--port", "sim://?realtime=1",
         "--recipe", BINARY, "--out", str(out), "--quiet"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        f = out / "frames.csv"
        if f.exists() and f.stat().st_size > 20000:
            break
        time.sleep(0.2)
    time.sleep(0.5)
    p.send_signal(signal.SIGKILL)
    p.wait()
    run = read_run(out)
    assert len(run.t) > 40
    assert np.all(np.diff(run.col("seq")) == 1)
    assert not (out / "summary.json").exists()


def test_sigterm_is_a_graceful_abort(tmp_path):
    out = tmp_path / "t"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    p = subprocess.Popen(
        [sys.executable, "-m", "smarig", "run", "binary", "--port", "sim://?realtime=1",
         "--recipe", BINARY, "--out", str(out), "--quiet"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and not (out / "frames.csv").exists():
        time.sleep(0.1)
    time.sleep(1.0)
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=10) == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "aborted" and "SIGTERM" in summary["reason"]
    assert summary["duties_zeroed"] is True


def test_existing_run_dir_is_never_overwritten(tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / "frames.csv").write_text("precious\n")
    rc = main(["run", "binary", "--port", "sim://", "--recipe", BINARY, "--out", str(out), "--quiet"])
    assert rc == 2 and "never overwrites" in capsys.readouterr().err
    assert (out / "frames.csv").read_text() == "precious\n"


@pytest.mark.slow
def test_profile_ch6_runs_the_decaying_triangles(tmp_path):
    out = tmp_path / "p"
    rc = main(["run", "profile", "--port", "sim://", "--recipe", str(ROOT / "configs/profile_ch6.yaml"),
               "--out", str(out), "--quiet"])
    run = read_run(out)
    assert rc == 0 and run.meta["port"].startswith("sim://?wires=ch6&ambient=22")
    v = run.wire("ch6", "volts")
    # six peaks, decaying from 2.35 V to 1.47 V (PWM-quantised: 5/255 V steps), until the
    # inner reversals start at 3903 s (five peaks 1.47-2.35 V that do not return to 0 V)
    from scipy.signal import find_peaks

    peaks, _ = find_peaks(np.where(run.t < 3903.0, v, 0.0), prominence=0.5)
    assert len(peaks) == 6
    inner, _ = find_peaks(np.where(run.t >= 3903.0, v, 0.0), prominence=0.3)
    assert [round(float(x), 1) for x in v[inner]] == [1.5, 1.6, 0.6, 1.9]
    assert v[peaks[0]] == pytest.approx(2.35, abs=0.02) and v[peaks[-1]] == pytest.approx(1.47, abs=0.02)
    assert np.all(np.diff(v[peaks]) < 0)


def test_legacy_sketch_is_refused_without_the_explicit_opt_in(tmp_path, capsys):
    out = tmp_path / "l0"
    rc = main(["run", "binary", "--port", "sim://?firmware=legacy", "--recipe", BINARY, "--out", str(out),
               "--quiet", "--duration", "15"])
    err = capsys.readouterr().err
    assert rc == 3 and "without a watchdog" in err and "--allow-no-watchdog" in err
    run = read_run(out)
    assert run.t.size == 0 and run.summary["status"] == "failed"


def test_legacy_sketch_is_detected_and_driven(tmp_path, capsys):
    out = tmp_path / "l"
    rc = main(["run", "binary", "--port", "sim://?firmware=legacy", "--recipe", BINARY, "--out", str(out),
               "--quiet", "--duration", "15", "--allow-no-watchdog"])
    run = read_run(out)
    err = capsys.readouterr().err
    assert "the heater stays on" in err  # said at start, in words an operator reads
    assert run.summary["no_watchdog"] is True
    assert [e["kind"] for e in run.events][0] == "no_watchdog"
    assert rc == 0 and run.meta["hello"]["legacy"] is True
    assert (run.wire("sma1", "duty")[run.t > 6] == 255).any()  # the sketch applied our duties
    assert run.col("disp_mm").max() > 0.3


def test_a_controller_safety_cut_fails_the_run_with_its_reason(tmp_path):
    out = tmp_path / "cut"
    rc = main(["run", "prfc", "--port", "sim://", "--recipe", str(ROOT / "configs/prfc.yaml"),
               "--out", str(out), "--quiet", "--duration", "60",
               "--set", "controller.heating.max_heat_s=2",
               "--set", "controller.heating.heat_s_per_wire={}"])  # no heating time before the cut
    run = read_run(out)
    assert rc == 1 and run.summary["status"] == "failed"
    assert "R_af not reached within 2 s" in run.summary["reason"]
    assert run.summary["duties_zeroed"] is True
    assert run.wire("sma1", "duty_cmd")[-1] == 0
    assert [e["kind"] for e in run.events][-2:] == ["cut", "safe_stop"]
