"""A damaged run directory (a file cut short, a byte flipped, a cell overwritten, a header
reordered) gets ``error: <file>[:line]: damaged: ...`` and exit 4 from ``smarig analyze``,
``report`` and ``plot``, never a traceback; the files themselves are left as they were.

Found by mutating a recorded run at random: json, yaml, UTF-8 and float errors escaped the
reader as tracebacks.
"""

from __future__ import annotations

import shutil

import pytest

from _shared import BINARY
from smarig.cli import main

EXIT_ANALYSIS = 4


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "run"
    rc = main(["run", "binary", "--port", "sim://?seed=1", "--recipe", BINARY,
               "--duration", "70", "--out", str(out), "--quiet"])
    assert rc == 0
    return out


def _lines(text: str, i: int, new: str) -> str:
    lines = text.split("\n")
    lines[i] = new
    return "\n".join(lines)


DAMAGE = {
    "frames.csv, a byte that is not UTF-8": ("frames.csv", lambda b: b[:500] + b"\xff\xfe" + b[500:],
                                              "frames.csv: damaged: not UTF-8 text at byte 500"),
    "frames.csv, a cell overwritten": ("frames.csv", lambda b: _lines(b.decode(), 3, "x" + b.decode().split("\n")[3][1:]).encode(),
                                       "frames.csv:4: damaged: column 't_s' holds 'x"),
    "frames.csv, its header reordered": ("frames.csv", lambda b: _lines(b.decode(), 0, ",".join(reversed(b.decode().split("\n")[0].split(",")))).encode(),
                                         "frames.csv:2: damaged: column"),
    "run.yaml, not YAML": ("run.yaml", lambda b: b[:40] + b"\n  : : [\n" + b[40:], "run.yaml"),
    "run.yaml, a list": ("run.yaml", lambda b: b"- 1\n- 2\n", "run.yaml: damaged: expected a mapping, got list"),
    "summary.json, cut short": ("summary.json", lambda b: b[: len(b) // 2], "summary.json"),
    "summary.json, not UTF-8": ("summary.json", lambda b: b"\xc3(" + b, "summary.json: damaged: not UTF-8"),
    "events.csv, not UTF-8": ("events.csv", lambda b: b + b"\x9a\x9b", "events.csv: damaged: not UTF-8"),
}


@pytest.mark.parametrize("case", sorted(DAMAGE))
def test_a_damaged_file_is_named_and_left_alone(recorded, tmp_path, capsys, case):
    name, damage, message = DAMAGE[case]
    run = tmp_path / "run"
    shutil.copytree(recorded, run)
    f = run / name
    f.write_bytes(damage(f.read_bytes()))
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    for cmd in (["analyze", str(run), "--json"], ["report", str(run), "--out", str(tmp_path / "r.html")],
                ["plot", str(run), "--out", str(tmp_path / "plots")]):
        rc = main(cmd)
        err = capsys.readouterr().err
        assert rc == EXIT_ANALYSIS, (cmd[0], err)
        assert f"error: {run}" in err and message in err, (cmd[0], err)
        assert "Traceback" not in err
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_the_undamaged_run_still_reads(recorded, capsys):
    assert main(["analyze", str(recorded), "--json"]) == 0
    assert '"cycles"' in capsys.readouterr().out


def test_a_damaged_sweep_record_or_point_list_is_named(tmp_path):
    from smarig.sweep.spec import SweepError
    from smarig.sweep.store import SweepDir

    sd = SweepDir(tmp_path / "sw")
    sd.create({"mode": "binary"}, [{"set": {"rig.ambient_c": 24}}, {"set": {"rig.ambient_c": 26}}])
    sd.write_record({"point": 0, "status": "success"})
    assert sd.read_record(0)["status"] == "success"
    sd.record_path(0).write_bytes(b'{"point": 0, "sta')
    with pytest.raises(SweepError, match=r"000000\.json: damaged"):
        sd.read_record(0)
    pts = tmp_path / "sw" / "points.jsonl"
    pts.write_text(pts.read_text() + '{"point": 2, \n')
    with pytest.raises(SweepError, match=r"points\.jsonl:3: damaged"):
        list(sd.points())
