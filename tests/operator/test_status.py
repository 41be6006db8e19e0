"""The live status of ``smarig run``: a rich panel on a terminal, plain lines otherwise."""

from __future__ import annotations

import io
import json
import re
import subprocess

import pytest
from cli_session import cli_env, strip_ansi
from rich.console import Console

from _shared import BINARY, INTERLOCK, ROOT, smarig_argv
from smarig.cli.ui.status import Fanout, PlainStatus, RichStatus, make_observer
from smarig.runner import Snapshot


def _snap(**kw) -> Snapshot:
    base = dict(t_s=12.5, duration_s=60.0, frames=251, bad_frames=3, wires=["sma1", "sma2"],
                states=("heating", "cooling"), r_ohm=(1.5123, float("nan")),
                r_ref_ohm=(1.45, None), duties=(255, 0), disp_mm=0.4321, ref_mm=0.5,
                force_n=3.21, state="cycle 2", frame_rate_hz=20.0)
    base.update(kw)
    return Snapshot(**base)


def _render(view: RichStatus) -> str:
    c = Console(file=io.StringIO(), width=110, force_terminal=True, color_system=None)
    c.print(view)
    return c.file.getvalue()


def test_panel_shows_every_field_the_operator_needs():
    view = RichStatus(console=Console(file=io.StringIO()))
    view.info = {"mode": "prfc", "port": "/dev/ttyACM0", "run_dir": "runs/x", "wires": ["sma1", "sma2"]}
    view.on_frame(_snap())
    out = _render(view)
    assert "smarig run prfc" in out and "/dev/ttyACM0" in out and "runs/x" in out
    assert "21%" in out  # 12.5 of 60 s
    assert "elapsed 12.5 s of 60.0 s, 47.5 s left" in out
    row1 = next(line for line in out.splitlines() if "sma1" in line)
    assert re.search(r"sma1\s+heating\s+1\.5123\s+1\.4500\s+255/255\s+5\.00 V", row1), row1
    row2 = next(line for line in out.splitlines() if "sma2" in line and "cooling" in line)
    assert re.search(r"sma2\s+cooling\s+-\s+-\s+0/255\s+0\.00 V", row2), row2
    assert "displacement +0.432 mm (ref +0.500 mm)" in out and "force 3.21 N" in out
    assert "frames 251 at 20.0 Hz, 3 bad" in out and "controller state cycle 2" in out
    assert "interlocks armed, none tripped" in out


def test_panel_without_duration_and_with_tripped_interlock():
    view = RichStatus(console=Console(file=io.StringIO()))
    view.info = {"mode": "binary", "port": "sim://", "run_dir": "r", "wires": ["sma1"]}
    view.on_frame(_snap(duration_s=float("inf"), wires=["sma1"], states=("heating",),
                        r_ohm=(1.5,), r_ref_ohm=(), duties=(255,), ref_mm=None))
    out = _render(view)
    assert "no fixed duration" in out and "%" not in out
    view.summary = {"status": "failed", "reason": "interlock max_full_power: sma1 ...",
                     "interlock": "interlock max_full_power", "duties_zeroed": True, "wall_s": 9.0}
    out = _render(view)
    assert "interlock TRIPPED: interlock max_full_power" in out
    assert "failed: interlock max_full_power: sma1" in out and "heaters commanded off" in out


def test_on_frame_is_cheap_and_copies_at_most_a_few_times_per_second():
    import time

    view = RichStatus(console=Console(file=io.StringIO()), refresh_hz=4)
    snap = _snap()
    t0 = time.perf_counter()
    for i in range(20000):
        snap.frames = i
        view.on_frame(snap)
    per_frame_us = (time.perf_counter() - t0) / 20000 * 1e6
    assert per_frame_us < 20, per_frame_us
    assert view._snap is not snap  # a copy, never the runner's live object


def test_plain_lines_every_few_device_seconds():
    buf = io.StringIO()
    st = PlainStatus(every_s=5.0, stream=buf)
    st.on_start({"mode": "binary", "port": "sim://", "run_dir": "r"})
    for k in range(0, 241):
        st.on_frame(_snap(t_s=k * 0.05, frames=k + 1))
    st.on_end({"interlock": None})
    lines = buf.getvalue().splitlines()
    assert lines[0] == "run binary on sim:// -> r"
    assert [ln.split()[0] for ln in lines[1:]] == ["t=", "t=", "t="]  # t = 0, 5, 10 s
    assert "sma1[heating R=1.5123 Rref=1.4500 d=255]" in lines[-1]
    assert "disp=+0.432mm ref=+0.500mm F=3.21N" in lines[-1] and "bad=3" in lines[-1]
    assert "\x1b" not in buf.getvalue()


def test_make_observer_choices():
    assert make_observer(quiet=True) is None
    assert isinstance(make_observer(stream=io.StringIO()), PlainStatus)  # not a terminal
    assert isinstance(make_observer(plain=False, stream=io.StringIO()), RichStatus)
    extra = PlainStatus(stream=io.StringIO())
    assert make_observer(quiet=True, extra=extra) is extra
    fan = make_observer(stream=io.StringIO(), extra=extra)
    assert isinstance(fan, Fanout) and fan.observers[1] is extra


# ------------------------------------------------------------------ the CLI itself


@pytest.mark.slow
def test_cli_under_a_terminal_draws_a_live_panel(pty_run, tmp_path):
    out = tmp_path / "run"
    r = pty_run(["run", "binary", "--port", "sim://?realtime=1", "--recipe", BINARY,
                 "--out", str(out), "--duration", "2.5",
                 "--set", "controller.heat_start_s=0.5", "--set", "controller.heat_s=1.2"])
    rc = r.finish(timeout_s=40)
    text = r.text
    assert rc == 0, text
    # redrawn while running: several distinct elapsed times, heating shown mid-run
    elapsed = set(re.findall(r"elapsed (\d+\.\d) s of 2\.5 s", text))
    assert len(elapsed) >= 3, text
    assert re.search(r"sma1\s+heating\s+\d\.\d{4}\s+-\s+255/255\s+5\.00 V", text), text
    assert "100%" in text and "elapsed 2.5 s of 2.5 s, 0.0 s left" in text
    assert re.search(r"frames 51 at 2\d\.\d Hz, 0 bad", text), text
    assert "success: completed 2.5 s; heaters commanded off" in text
    assert "status: success (completed 2.5 s)" in text
    assert "\x1b[" in r.raw.decode()  # it really was the rich view, with escapes


@pytest.mark.slow
def test_ctrl_c_typed_at_the_terminal_aborts_with_heaters_off(pty_run, tmp_path):
    out = tmp_path / "c"
    r = pty_run(["run", "binary", "--port", "sim://?realtime=1", "--recipe", BINARY,
                 "--out", str(out), "--duration", "30",
                 "--set", "controller.heat_start_s=0.3", "--set", "controller.heat_s=20",
                 "--set", "interlocks.max_full_power_s=30"])
    assert r.read_until(r"elapsed 1\.\d s of 30\.0 s", 30), r.text
    r.press_ctrl_c()
    rc = r.finish()
    text = r.text
    assert rc == 130, text
    assert "stopping (heaters off)... press Ctrl-C again within 3 s to stop at once" in text
    assert "aborted: interrupted by Ctrl-C; heaters commanded off" in text
    assert "status: aborted (interrupted by Ctrl-C)" in text
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "aborted" and s["duties_zeroed"] is True
    assert 1.0 <= s["duration_s"] < 5.0


def test_cli_terminal_panel_shows_the_tripped_interlock(pty_run, tmp_path):
    r = pty_run(["run", "profile", "--port", "sim://", "--recipe", INTERLOCK, "--out",
                 str(tmp_path / "i")])
    rc = r.finish()
    text = r.text
    assert rc == 1, text
    assert "interlock TRIPPED: interlock max_full_power" in text
    assert "failed: interlock max_full_power: sma1 heated at duty >= 230" in text
    assert "heaters commanded off" in text


def test_cli_without_terminal_prints_plain_lines(tmp_path):
    out = tmp_path / "p"
    p = subprocess.run(smarig_argv("run", "binary", "--port", "sim://", "--recipe", BINARY,
                                   "--out", str(out), "--duration", "12"),
                       env=cli_env(), cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    err = p.stderr.splitlines()
    assert err[0] == f"run binary on sim://?wires=sma1 (smarig firmware 0.1.0, protocol 1) -> {out}"
    ticks = [ln for ln in err if ln.startswith("t=")]
    assert [float(re.match(r"t=\s*([\d.]+)/12s", ln).group(1)) for ln in ticks] == [0, 5, 10]
    assert "sma1[heating" in ticks[1] and "d=255" in ticks[1] and "rate=20.0Hz" in ticks[1]
    assert "\x1b" not in p.stderr + p.stdout
    assert p.stdout.splitlines()[0] == "status: success (completed 12 s)"
    assert json.loads((out / "summary.json").read_text())["status"] == "success"


@pytest.mark.slow
def test_dumb_terminal_and_plain_flag_fall_back_to_lines(pty_run, tmp_path):
    r = pty_run(["run", "binary", "--port", "sim://", "--recipe", BINARY, "--out",
                 str(tmp_path / "d"), "--duration", "6"], env=cli_env(TERM="dumb"))
    assert r.finish() == 0
    assert re.search(r"^t=\s+5\.0/6s pulse1of1 sma1\[heating", r.text, re.M), r.text
    assert "elapsed" not in r.text
    r = pty_run(["run", "binary", "--port", "sim://", "--recipe", BINARY, "--out",
                 str(tmp_path / "p"), "--duration", "6", "--plain"])
    assert r.finish() == 0
    assert re.search(r"^t=\s+5\.0/6s", r.text, re.M) and "elapsed" not in r.text


def test_quiet_prints_only_the_final_lines(tmp_path):
    p = subprocess.run(smarig_argv("run", "binary", "--port", "sim://", "--recipe", BINARY,
                                   "--out", str(tmp_path / "q"), "--duration", "6", "--quiet"),
                       env=cli_env(), cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0
    assert p.stderr == ""
    assert strip_ansi(p.stdout).startswith("status: success")


def test_fanout_calls_each_observer_in_order():
    calls = []

    class Rec:
        def __init__(self, name):
            self.name = name

        def on_start(self, info):
            calls.append((self.name, "start"))

        def on_frame(self, snap):
            calls.append((self.name, "frame"))

        def on_end(self, summary):
            calls.append((self.name, "end"))

    f = Fanout(Rec("a"), None, Rec("b"))
    f.on_start({})
    f.on_frame(_snap())
    f.on_end({})
    assert calls == [("a", "start"), ("b", "start"), ("a", "frame"), ("b", "frame"),
                     ("a", "end"), ("b", "end")]


def test_vanishing_port_under_a_terminal(pty_run, tmp_path):
    """Log warnings print above the panel (not through it); the panel says the heaters
    could not be commanded off, and the command says what protects the rig then."""
    r = pty_run(["run", "binary", "--port", "sim://?vanish_s=2", "--recipe", BINARY, "--out",
                 str(tmp_path / "v")])
    rc = r.finish()
    text = r.text
    assert rc == 1, text
    assert text.count("WARNING smarig.runner.loop: could not command duties 0 on sim://") == 2
    for line in text.splitlines():  # each warning on a line of its own, not inside the box
        if "WARNING" in line:
            assert line.startswith("WARNING") and "│" not in line, line
    assert re.search(r"failed: port sim://\?vanish_s=2&wires=sma1 vanished: ", text)
    assert "could NOT command the heaters off" in text
    assert "warning: could not command the heaters off; the firmware watchdog zeroes them" in text


def test_plain_view_names_the_tripped_interlock(capsys, tmp_path):
    from smarig.cli import main

    rc = main(["run", "profile", "--port", "sim://", "--recipe", INTERLOCK, "--out",
               str(tmp_path / "i")])
    cap = capsys.readouterr()
    assert rc == 1
    assert "interlock tripped: interlock max_full_power" in cap.err
    assert "status: failed (interlock max_full_power: sma1 heated at duty >= 230 for 3." in cap.out


def test_rich_view_restores_everything_even_without_on_end():
    import logging
    import sys

    switch = sys.getswitchinterval()
    handler = logging.StreamHandler(sys.stderr)
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        view = RichStatus(console=Console(file=io.StringIO(), force_terminal=True, width=100))
        view.on_start({"mode": "binary", "port": "sim://", "run_dir": "r", "wires": ["sma1"],
                       "duration_s": 10})
        assert sys.getswitchinterval() <= 0.0005  # short while drawing
        assert handler.stream is not view._rehomed[0][1]  # logs go above the panel
        Fanout(view).close()  # as cmd_run does when the run raised before on_end
        assert sys.getswitchinterval() == switch and handler.stream is sys.stderr
        assert view._live is None
        view.close()  # idempotent
    finally:
        root.removeHandler(handler)


@pytest.mark.slow
def test_panel_and_plot_file_together_under_a_terminal(pty_run, tmp_path):
    png = tmp_path / "live.png"
    r = pty_run(["run", "binary", "--port", "sim://", "--recipe", BINARY, "--out",
                 str(tmp_path / "p"), "--duration", "15", "--plot-file", str(png)])
    rc = r.finish()
    text = r.text
    assert rc == 0, text
    assert "success: completed 15 s; heaters commanded off" in text
    assert f"live plot: {png}" in text
    assert png.stat().st_size > 10000
    assert "Traceback" not in text and "Warning" not in text  # the plot process kept quiet


def test_a_broken_view_never_ends_the_experiment(tmp_path, caplog):
    import logging

    from smarig.recipe import load_recipe
    from smarig.runner import Runner

    class Broken:
        def __init__(self):
            self.frames = 0

        def on_start(self, info):
            pass

        def on_frame(self, snap):
            self.frames += 1
            if self.frames == 50:
                raise ZeroDivisionError("a bug in a view")

        def on_end(self, summary):
            raise AssertionError("dropped views are not called again")

    class Count(Broken):
        def on_frame(self, snap):
            self.frames += 1

        def on_end(self, summary):
            self.summary = summary

    caplog.set_level(logging.WARNING)
    broken, count = Broken(), Count()
    res = Runner(load_recipe(BINARY), "sim://", tmp_path / "r", duration_s=10,
                 observer=Fanout(broken, count)).run()
    assert res.status == "success" and res.summary["frames"] == 201
    assert broken.frames == 50 and count.frames >= 200 and count.summary["status"] == "success"
    assert any("live view Broken failed in on_frame (ZeroDivisionError: a bug in a view)"
               in r.getMessage() for r in caplog.records)


def test_a_drawing_error_shows_in_the_panel_instead_of_killing_rich():
    view = RichStatus(console=Console(file=io.StringIO()))
    view.info = {"mode": "binary", "port": "sim://", "run_dir": "r", "wires": ["sma1"]}
    view.on_frame(_snap(wires=["sma1"], duties=("not a number",)))
    assert "(status view error: ValueError" in _render(view)
