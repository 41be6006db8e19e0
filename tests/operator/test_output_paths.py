"""An output path that cannot be written (here: under a regular file) gets ``error: <path>:
<reason>`` and a failing exit code, never a traceback; commissioning finds it before it
heats anything."""

from __future__ import annotations

import pytest

from _shared import BINARY, ROOT
from smarig.cli import main


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "run"
    assert main(["run", "binary", "--port", "sim://?seed=1", "--recipe", BINARY,
                 "--duration", "20", "--out", str(out), "--quiet"]) == 0
    return out


def _main(capsys, *args: str) -> tuple[int, str]:
    rc = main(list(args))
    cap = capsys.readouterr()
    return rc, cap.out + cap.err


def test_report_plot_and_sweep_name_the_path(recorded, tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory\n")
    for args, path in (
        (["report", str(recorded), "--out", str(blocker / "r.html")], blocker / "r.html"),
        (["plot", str(recorded), "--out", str(blocker / "plots")], blocker / "plots"),
        (["sweep", BINARY, "--out", str(blocker / "sw"), "--quiet", "--jobs", "1",
          "--grid", "rig.ambient_c=22"], blocker / "sw"),
    ):
        rc, text = _main(capsys, *args)
        assert rc == 1, (args[0], text)
        assert f"error: {path}" in text and "Not a directory" in text, (args[0], text)
        assert "Traceback" not in text


def test_commissioning_refuses_an_out_or_work_it_cannot_write_before_it_heats(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory\n")
    prfc = str(ROOT / "configs" / "prfc.yaml")
    work = tmp_path / "work"
    rc, text = _main(capsys, "commission", "--port", "sim://", "--recipe", prfc,
                     "--out", str(blocker / "rig.yaml"), "--work", str(work))
    assert rc == 2 and f"error: --out {blocker}: cannot write there" in text, text
    assert "nothing was run" in text and not work.exists()
    rc, text = _main(capsys, "commission", "--port", "sim://", "--recipe", prfc,
                     "--out", str(tmp_path / "rig.yaml"), "--work", str(blocker / "w"))
    assert rc == 2 and f"error: --work {blocker / 'w'}: cannot write there" in text, text
    assert not (tmp_path / "rig.yaml").exists()


def test_a_malformed_dask_address_is_usage_before_any_work(recorded, tmp_path, capsys):
    rc, text = _main(capsys, "sweep", BINARY, "--out", str(tmp_path / "sw"), "--quiet",
                     "--dask", "nohost:1", "--grid", "rig.ambient_c=22")
    assert rc == 2 and "error: --dask nohost:1: expected tcp://HOST:8786" in text
    assert not (tmp_path / "sw").exists()
    rc, text = _main(capsys, "fit", str(recorded), "--out", str(tmp_path / "f.yaml"),
                     "--dask", "nohost:1")
    assert rc == 2 and "error: --dask nohost:1" in text


def test_fit_refuses_nonsense_counts_before_any_work(recorded, tmp_path, capsys):
    out = tmp_path / "f.yaml"
    for args, msg in ((["--starts", "0"], "--starts: expected at least 1 optimiser start"),
                      (["--jobs", "0"], "--jobs: expected at least 1 process"),
                      (["--ambient", "nan"], "--ambient: expected a temperature")):
        rc, text = _main(capsys, "fit", str(recorded), "--out", str(out), "--no-figure", *args)
        assert rc == 2 and f"error: {msg}" in text, (args, text)
        assert not out.exists()  # --starts 0 used to run one start, its record saying "--starts 0"
