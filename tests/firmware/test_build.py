"""The firmware builds from source with its Makefile (arduino-mk)."""

from __future__ import annotations

import subprocess

import pytest

from smarig.sim.avr import firmware_dir

pytestmark = pytest.mark.firmware


def test_make_builds_elf_and_hex_from_clean(tmp_path):
    out = tmp_path / "build"
    res = subprocess.run(
        ["make", "-C", str(firmware_dir()), f"OBJDIR={out}"], capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr[-2000:]
    elf = out / "smarig.elf"
    hex_ = out / "smarig.hex"
    head = elf.read_bytes()[:20]
    assert head[:4] == b"\x7fELF"
    assert int.from_bytes(head[18:20], "little") == 83  # EM_AVR
    lines = hex_.read_text().splitlines()
    assert lines[0].startswith(":") and lines[-1] == ":00000001FF"
    code_bytes = sum(int(line[1:3], 16) for line in lines if line[7:9] == "00")
    # a real program, far below the Mega's 256 KB flash (the sketch is ~6 KB)
    assert 2_000 < code_bytes < 64_000
    # the sketch's own objects were compiled with the Makefile's settings
    assert "-DSMARIG_N_WIRES=2" in res.stdout


def test_three_wire_build_compiles(tmp_path):
    out = tmp_path / "build3"
    res = subprocess.run(
        ["make", "-C", str(firmware_dir()), "WIRES=3", f"OBJDIR={out}"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert (out / "smarig.hex").stat().st_size > 1000
