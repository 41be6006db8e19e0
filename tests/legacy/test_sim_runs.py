"""``smarig run binary`` against the sim:// emulation of the thesis's sketch, both readings,
compared with the same run on the emulated smarig firmware (same plant, same seed).

The comparison is between runs made here, never against typed numbers: the plant
is recalibrated from time to time.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from _shared import ROOT
from smarig.cli import main
from smarig.record import read_run

BINARY = ROOT / "configs" / "binary.yaml"
DURATION = "80"  # the cooling tail must be flat for smarig analyze


def run_binary(out: Path, port: str, recipe: Path = BINARY, duration: str = DURATION) -> int:
    return main(
        [
            "run",
            "binary",
            "--allow-no-watchdog",  # a legacy board has no watchdog: opted in
            "--port",
            port,
            "--recipe",
            str(recipe),
            "--out",
            str(out),
            "--quiet",
            "--duration",
            duration,
        ]
    )


def analyze(out: Path, capsys) -> dict:
    capsys.readouterr()
    assert main(["analyze", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["cycles"]) == 1
    return doc["cycles"][0]


def recipe_with(tmp: Path, **rig) -> Path:
    data = yaml.safe_load(BINARY.read_text())
    data["rig"]["allow_no_watchdog"] = True  # a legacy board has no watchdog: opted in
    data["rig"].update(rig)
    p = tmp / "recipe.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("legacy-sim")
    ch1 = recipe_with(tmp, channels=[1])
    ports = {
        "smarig": ("sim://?wires=sma1&seed=1", BINARY),
        "reply": ("sim://?firmware=legacy&sketch=reply&wires=sma1&seed=1", BINARY),
        "stream": ("sim://?firmware=legacy&sketch=stream&wires=sma1&seed=1", BINARY),
        "reply-ch1": ("sim://?firmware=legacy&sketch=reply&wires=sma1&channels=1&seed=1", ch1),
    }
    out = {}
    for name, (port, recipe) in ports.items():
        rc = run_binary(tmp / name, port, recipe)
        out[name] = (rc, tmp / name)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", ["reply", "reply-ch1", "stream"])
def test_legacy_run_succeeds_with_no_bad_lines(runs, name):
    rc, out = runs[name]
    run = read_run(out)
    s = run.summary
    assert rc == 0 and s["status"] == "success" and s["bad_frames"] == 0
    assert s["duties_zeroed"] is True  # the sketch echoed 0,0,0
    assert run.meta["protocol"] == "legacy" and run.meta["hello"]["watchdog_ms"] == 0
    # paced to the recipe's 20 Hz (the stream sketch to within its 2 ms per command byte)
    assert s["frames"] == pytest.approx(80 * 20, rel=0.03)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["reply", "reply-ch1", "stream"])
def test_legacy_run_matches_the_smarig_firmware(runs, name, capsys):
    """Both readings: the stream sketch is paced by padded commands (its measurement
    pulses at the recipe's rate, not at its own ~66 Hz)."""
    ref = analyze(runs["smarig"][1], capsys)
    got = analyze(runs[name][1], capsys)
    for k in ("T_ab_s", "T_bc_s", "T_cd_s"):
        assert got[k] == pytest.approx(ref[k], rel=0.10), k
    assert got["max_disp_mm"] == pytest.approx(ref["max_disp_mm"], abs=0.02)
    assert got["energy_j"] == pytest.approx(ref["energy_j"], rel=0.02)


def test_wrong_channel_fails_with_a_clear_reason(tmp_path):
    # the wire is on sketch channel 1, the recipe says channel 0 (the default)
    rc = run_binary(
        tmp_path / "w", "sim://?firmware=legacy&wires=sma1&channels=1&seed=1", duration="10"
    )
    s = read_run(tmp_path / "w").summary
    assert rc == 1 and s["status"] == "failed" and s["interlock"] == "interlock no_resistance"
    assert "rig.channels" in s["reason"] and s["duties_zeroed"] is True


def _garbling_opener(bad: callable):
    """``open_link`` for the runner: sim:// whose sketch prints the lines ``bad(n)`` picks
    with a ';' for a ',' (unparseable)."""
    import serial

    from smarig.transport import Link

    def opener(url, protocol="auto", n_wires=None):
        port = serial.serial_for_url(url, timeout=0.25)
        dev = port.device
        real = dev._pass
        count = [0]

        def garbled(start):
            real(start)
            count[0] += 1
            if bad(count[0]):
                t, line = dev._pending[-1]
                dev._pending[-1] = (t, line.replace(b",", b";", 2))

        dev._pass = garbled
        return Link(port, protocol, n_wires, url=url)

    return opener


@pytest.mark.parametrize(
    ("sketch", "bad"),
    [("stream", lambda n: n % 2 == 0), ("reply", lambda n: n % 3 == 0)],
    ids=["stream-every-other-line", "reply-every-third-line"],
)
def test_mostly_bad_lines_fail_the_run(tmp_path, sketch, bad):
    from smarig.recipe import load_recipe
    from smarig.runner import Runner

    loaded = load_recipe(recipe_with(tmp_path, protocol="legacy"), mode="binary")
    port = f"sim://?firmware=legacy&sketch={sketch}&wires=sma1&seed=1"
    res = Runner(loaded, port, tmp_path / "r", duration_s=10, open_link=_garbling_opener(bad)).run()
    s = res.summary
    assert res.status == "failed" and s["interlock"] == "interlock bad_lines", s["reason"]
    assert "lines were bad" in s["reason"] and s["duties_zeroed"] is True


def test_start_line_and_run_yaml_name_the_kind_found(tmp_path, capsys):
    rc = main(["run", "binary", "--allow-no-watchdog", "--port",
               "sim://?firmware=legacy&wires=sma1", "--recipe",
               str(BINARY), "--out", str(tmp_path / "l"), "--plain", "--duration", "2"])
    err = capsys.readouterr().err
    assert rc == 0
    assert "WARNING: this board has no watchdog" in err
    start = [ln for ln in err.splitlines() if ln.startswith("run binary on ")]
    assert start and "(legacy thesis sketch: no watchdog, paced to 20 Hz)" in start[0]
    meta = yaml.safe_load((tmp_path / "l" / "run.yaml").read_text())
    assert meta["protocol"] == "legacy" and meta["hello"]["legacy"] is True
