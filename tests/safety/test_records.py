"""Records that do not lie: a slow disk does not starve the loop, a full disk still ends
with a summary naming the last complete row, run directories are claimed atomically,
a closed stdout is not a failure."""

from __future__ import annotations

import errno
import json
import multiprocessing as mp
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import smarig.record.writer as writer_mod
from _shared import BINARY, ROOT, src_env
from smarig.errors import SmarigError
from smarig.recipe import load_recipe
from smarig.record import RunWriter, new_run_dir, read_run
from smarig.runner import Runner


def _loaded(*over: str):
    return load_recipe(Path(BINARY), mode="binary", overrides=list(over))


@pytest.mark.slow
def test_a_slow_fsync_does_not_trip_the_device_watchdog(rig, monkeypatch, tmp_path):
    real = os.fsync

    def slow(fd):
        time.sleep(0.8)
        real(fd)

    monkeypatch.setattr(writer_mod.os, "fsync", slow)
    board = rig.board()
    r = Runner(_loaded("controller.heat_start_s=0.3", "controller.heat_s=2"), board.path,
               tmp_path / "slow", duration_s=3.5, command_line=["test"])
    res = r.run()
    assert res.status == "success", res.reason
    assert res.summary["watchdog_trips"] == 0 and res.summary["degraded"] is False
    assert not [e for e in board.events("duties") if e.get("wd")]
    assert max(r.writer.sync_s) >= 0.8  # the disk really was slow
    run = read_run(tmp_path / "slow")
    assert run.summary["record"]["complete"] is True
    assert run.summary["record"]["rows_written"] == run.t.size == res.summary["frames"]


def test_a_full_disk_ends_with_heaters_off_a_summary_and_no_torn_row(monkeypatch, tmp_path, capsys):
    real_write = os.write
    budget = {"frames": 20000}  # bytes frames.csv may take before the disk is "full"

    def write(fd, data):
        name = os.readlink(f"/proc/self/fd/{fd}")
        if name.endswith("frames.csv"):
            left = budget["frames"]
            if left <= 0:
                raise OSError(errno.ENOSPC, "No space left on device")
            if len(data) > left:  # part of the chunk fits, then the disk is full
                budget["frames"] = 0
                return real_write(fd, bytes(data[:left]))
            budget["frames"] -= len(data)
        return real_write(fd, data)

    def no_room(path, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(writer_mod.os, "write", write)
    monkeypatch.setattr(writer_mod, "_dump_json", no_room)
    out = tmp_path / "full"
    sent = []
    from smarig.transport import open_link

    def opener(url, **kw):
        link = open_link(url, **kw)
        orig = link.send
        link.send = lambda c: (sent.append(c), orig(c))[1]
        return link

    res = Runner(_loaded(), "sim://?seed=1", out, duration_s=60, open_link=opener,
                 command_line=["test"]).run()
    err = capsys.readouterr().err
    assert res.status == "failed" and "No space left on device" in res.reason
    assert type(sent[-2]).__name__ == "Stop" and not any(sent[-1].duties)
    rec = res.summary["record"]
    assert rec["complete"] is False and 0 < rec["rows_written"] < rec["rows"]
    lines = (out / "frames.csv").read_text().splitlines()
    n_cols = len(lines[0].split(","))
    assert len(lines) - 1 == rec["rows_written"]  # no torn row: every row is whole
    assert all(len(ln.split(",")) == n_cols for ln in lines[1:])
    assert (out / "frames.csv").read_text().endswith("\n")
    assert float(lines[-1].split(",")[0]) == pytest.approx(rec["last_complete_row_t_s"])
    # the summary is in the temporary directory and on stderr, naming the last row
    assert f"ends at its last complete row ({rec['rows_written']} rows" in err
    assert "no room in the run directory" in err
    path = err.split("written to ", 1)[1].split(" (no room", 1)[0]
    assert json.loads(Path(path).read_text())["status"] == "failed"
    os.unlink(path)
    events = (out / "events.csv").read_text()
    assert ",safe_stop,heaters off" in events


def _claim(path: str, q) -> None:
    try:
        w = RunWriter(path, ["sma1"])
        w.close({"status": "success"})
        q.put("ok")
    except SmarigError:
        q.put("refused")


def test_two_runs_on_one_out_exactly_one_claims_it(tmp_path):
    ctx = mp.get_context("fork")
    for i in range(20):
        q = ctx.Queue()
        path = str(tmp_path / f"d{i}")
        ps = [ctx.Process(target=_claim, args=(path, q)) for _ in range(2)]
        for p in ps:
            p.start()
        for p in ps:
            p.join(10)
        got = sorted(q.get(timeout=5) for _ in ps)
        assert got == ["ok", "refused"], (i, got)


def test_run_dirs_made_in_the_same_second_are_distinct(tmp_path):
    import datetime as dt

    when = dt.datetime(2026, 1, 1, tzinfo=dt.timezone.utc)
    dirs = [new_run_dir(tmp_path, "binary", when) for _ in range(5)]
    assert len(set(dirs)) == 5 and all(d.is_dir() for d in dirs)
    assert dirs[1].name == "20260101T000000Z-binary-2"


@pytest.mark.slow
def test_a_closed_stdout_is_not_a_failure(tmp_path):
    out = tmp_path / "pipe"
    p = subprocess.Popen(
        [sys.executable, "-m", "smarig", "run", "binary", "--port", "sim://", "--recipe", BINARY,
         "--out", str(out), "--plain", "--duration", "20"],
        env=src_env(), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )
    p.stdout.readline()  # as `| head -1`: read a line, then close the pipe
    p.stdout.close()
    rc = p.wait(60)
    err = p.stderr.read().decode()
    assert rc == 0, err
    assert "Traceback" not in err and "BrokenPipe" not in err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "success"
