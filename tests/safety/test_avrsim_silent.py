"""avrsim:// with a board that never sends a byte (a three-line sketch): a read returns
at its timeout in device time instead of spinning (the sub-cycle step used to round to
zero cycles), and a non-blocking read simulates at most 1 s of device time."""

from __future__ import annotations

import subprocess
import sys

import pytest

from _shared import ROOT
from smarig.sim.avr import avr_toolchain_missing, toolchain_missing

MISSING = avr_toolchain_missing() + toolchain_missing()

CHECK = """
import sys, time, serial, smarig.transport
p = serial.serial_for_url("avrsim://?wires=sma1&elf=" + sys.argv[1], timeout=0.25)
for _ in range(4):
    assert p.read(100) == b""
t = p.device_time_s
assert 0.99 <= t <= 1.01, t
p.timeout = 0
assert p.read(100) == b""
assert 1.99 <= p.device_time_s <= 2.01, p.device_time_s
print("ok")
"""


@pytest.mark.firmware
@pytest.mark.skipif(bool(MISSING), reason=f"AVR toolchain/simavr absent: {MISSING}")
def test_a_silent_board_does_not_make_the_avrsim_read_spin(tmp_path):
    src = tmp_path / "silent.c"
    src.write_text("int main(void) {\n  for (;;) {}\n}\n")
    elf = tmp_path / "silent.elf"
    subprocess.run(["avr-gcc", "-mmcu=atmega2560", "-Os", "-o", str(elf), str(src)], check=True)
    r = subprocess.run([sys.executable, "-c", CHECK, str(elf)], cwd=ROOT, capture_output=True,
                       text=True, timeout=30,
                       env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
