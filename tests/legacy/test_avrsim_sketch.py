"""The stand-in for the thesis's sketch (tests/legacy/sketch) built with arduino-mk and run
in simavr through ``avrsim://?pins=thesis``: the real firmware path for a thesis-flashed board.

Busy ``delay()`` loops make this sketch simulate far slower than the smarig firmware
(about 0.3x real time on an idle core), so these tests keep to a few simulated
seconds; the full 70 s binary comparisons are opt-in (SMARIG_LEGACY_E2E=1).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
from pathlib import Path

import pytest
import serial
import yaml

from _shared import ROOT
from smarig.protocol import SetDuties
from smarig.protocol.legacy import parse_legacy_line
from smarig.sim.avr import avr_toolchain_missing, toolchain_missing
from smarig.transport import open_link
from smarig.types import Frame

SKETCH = Path(__file__).resolve().parent / "sketch"
_MISSING = avr_toolchain_missing() + toolchain_missing()
# no conftest.py here: tests/operator imports its own as ``conftest``
pytestmark = [
    pytest.mark.firmware,
    pytest.mark.skipif(
        bool(_MISSING),
        reason=f"AVR toolchain/simavr absent ({', '.join(_MISSING)}); run scripts/install-avr.sh",
    ),
]


def build_sketch(reply: int, wrong_channel: int = 0, garble: int = 0) -> Path:
    """Build one variant of the stand-in sketch; returns its ELF."""
    obj = SKETCH / f"build-r{reply}-w{wrong_channel}-g{garble}"
    cmd = [
        "make",
        "-C",
        str(SKETCH),
        f"REPLY={reply}",
        f"WRONG_CHANNEL={wrong_channel}",
        f"GARBLE={garble}",
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    elf = obj / "thesis_sketch.elf"
    assert res.returncode == 0 and elf.exists(), (res.stdout + res.stderr)[-2000:]
    return elf


@pytest.fixture(scope="session")
def sketches():
    """ELF per variant name: ``stream``, ``reply``, ``wrong-channel``, ``garbled``."""
    return {
        "stream": build_sketch(0),
        "reply": build_sketch(1),
        "wrong-channel": build_sketch(1, wrong_channel=1),
        "garbled": build_sketch(0, garble=1),
    }


BINARY = ROOT / "configs" / "binary.yaml"


def avr_url(elf: Path, pins: str = "thesis", **extra: str) -> str:
    q = "&".join(f"{k}={v}" for k, v in {"wires": "sma1", "settle_s": "0", **extra}.items())
    return f"avrsim://?{q}&pins={pins}&elf={elf}"


def _pass_ms(url: str, cmd: bytes, n: int = 8) -> float:
    """Mean time between lines when every line is answered at once with ``cmd``."""
    port = serial.serial_for_url(url, timeout=1)
    port.write(cmd)
    buf, stamps = b"", []
    while len(stamps) < n:
        buf += port.read(max(1, port.in_waiting))
        while b"\r\n" in buf:
            line, buf = buf.split(b"\r\n", 1)
            p = parse_legacy_line(line)
            if p.echo:
                stamps.append(p.millis)
                port.write(cmd)
    return statistics.mean(b - a for a, b in zip(stamps, stamps[1:], strict=False))


def _idle_ms(url: str) -> float:
    port = serial.serial_for_url(url, timeout=0.3)
    ms = [parse_legacy_line(ln).millis for ln in port.read(4000).split(b"\r\n")[:-1]]
    return statistics.mean(b - a for a, b in zip(ms, ms[1:], strict=False))


def test_the_emulation_keeps_the_real_sketchs_pace(sketches):
    """sim://'s legacy emulation against the built sketch, same host behaviour."""
    real = _pass_ms(avr_url(sketches["reply"]), b"100,0,0")
    emul = _pass_ms("sim://?firmware=legacy&sketch=reply&wires=sma1&settle_s=0", b"100,0,0")
    assert 1000 / real == pytest.approx(34, abs=2)  # answered line for line: ~34 Hz, not 20
    assert emul == pytest.approx(real, rel=0.03)
    real_idle = _idle_ms(avr_url(sketches["stream"]))
    emul_idle = _idle_ms("sim://?firmware=legacy&sketch=stream&wires=sma1&settle_s=0")
    assert emul_idle == pytest.approx(real_idle, rel=0.03)


@pytest.mark.parametrize("reading", ["reply", "stream"])
def test_smarig_drives_the_real_sketch(sketches, reading):
    link = open_link(avr_url(sketches[reading]), protocol="auto")
    link.configure_host(20)
    h = link.hello()
    assert h is not None and h.legacy and h.watchdog_ms == 0
    frames: list[Frame] = []
    while len(frames) < 12:
        for item in link.poll():
            if isinstance(item, Frame):
                frames.append(item)
                link.send(SetDuties((200,)))
    gaps = [b.t_ms - a.t_ms for a, b in zip(frames[2:], frames[3:], strict=False)]
    assert statistics.mean(gaps) == pytest.approx(50, abs=2)  # paced to the recipe's rate
    assert link.stats.bad_lines == 0 and frames[-1].duties[0] == 200
    assert link.legacy_streaming is (reading == "stream")
    v1, v2, v3 = frames[-1].taps[0]
    assert v1 <= 1023 and v2 - v3 > 100  # true readings (not the 1.5x accumulators)
    bench = link.port.bench
    assert bench.machine.level(0) == 200  # pin 3's compare register
    link.legacy_stop()
    assert link.legacy_stop_confirmed and bench.machine.level(0) == 0


def _run(sketch_elf: Path, tmp: Path, duration: float, interlocks=None, **rig):
    from smarig.recipe import load_recipe
    from smarig.runner import Runner

    data = yaml.safe_load(BINARY.read_text())
    data["rig"]["allow_no_watchdog"] = True  # a legacy board has no watchdog: opted in
    data["rig"].update(rig)
    data.setdefault("interlocks", {}).update(interlocks or {})
    p = tmp / "recipe.yaml"
    p.write_text(yaml.safe_dump(data))
    return Runner(
        load_recipe(p, mode="binary"), avr_url(sketch_elf), tmp / "run", duration_s=duration
    ).run()


def test_a_sketch_printing_another_channels_data_fails_the_run(sketches, tmp_path):
    # a short out-of-range time keeps the simulated seconds (slow here) few
    res = _run(sketches["wrong-channel"], tmp_path, 4.0, interlocks={"r_out_of_range_s": 0.3})
    s = res.summary
    assert res.status == "failed" and s["interlock"] == "interlock no_resistance", s["reason"]
    assert "rig.channels" in s["reason"] and s["duties_zeroed"] is True


def test_a_sketch_with_mostly_bad_lines_fails_the_run(sketches, tmp_path):
    res = _run(sketches["garbled"], tmp_path, 4.0, protocol="legacy")
    s = res.summary
    assert res.status == "failed" and s["interlock"] == "interlock bad_lines", s["reason"]


# ------------------------------------------------------------------ opt-in, long

E2E = pytest.mark.skipif(
    os.environ.get("SMARIG_LEGACY_E2E") != "1",
    reason="70 s binary runs of the sketch in simavr take minutes each: SMARIG_LEGACY_E2E=1",
)
DURATION = "70"


def _cli_run(port: str, recipe: Path, out: Path, capsys) -> tuple[dict, dict]:
    from smarig.cli import main
    from smarig.record import read_run

    assert (
        main(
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
                DURATION,
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main(["analyze", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["cycles"]) == 1
    return read_run(out).summary, doc["cycles"][0]


@E2E
@pytest.mark.slow
@pytest.mark.parametrize(
    ("variant", "pins", "channels"),
    [
        ("reply", "thesis", None),
        ("reply", "4:1:4:7,disp:15,load:11", [1]),
        ("stream", "thesis", None),
    ],
    ids=["reply-ch0", "reply-ch1", "stream-ch0"],
)
def test_binary_run_matches_the_smarig_firmware(
    sketches, tmp_path, capsys, variant, pins, channels
):
    _, ref = _cli_run("avrsim://?wires=sma1&seed=1", BINARY, tmp_path / "smarig", capsys)
    recipe = BINARY
    if channels is not None:
        data = yaml.safe_load(BINARY.read_text())
        data["rig"]["allow_no_watchdog"] = True  # a legacy board has no watchdog: opted in
        data["rig"]["channels"] = channels
        recipe = tmp_path / "recipe.yaml"
        recipe.write_text(yaml.safe_dump(data))
    url = f"avrsim://?wires=sma1&seed=1&pins={pins}&elf={sketches[variant]}"
    s, got = _cli_run(url, recipe, tmp_path / "legacy", capsys)
    assert s["status"] == "success" and s["bad_frames"] == 0
    for k in ("T_ab_s", "T_bc_s", "T_cd_s"):
        assert got[k] == pytest.approx(ref[k], rel=0.10), k
    assert got["max_disp_mm"] == pytest.approx(ref["max_disp_mm"], abs=0.02)
