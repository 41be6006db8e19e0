"""Locate and build the Arduino Mega firmware ELF (``firmware/arduino_mega``).

The firmware is built with its arduino-mk Makefile; one build folder per wire
count, ``firmware/arduino_mega/build-mega2560-<n>w/smarig.elf``.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import shutil
import subprocess
import threading
from pathlib import Path

from smarig.sim.avr._lib import AvrSimError, cache_dir

log = logging.getLogger(__name__)

_BUILD_LOCK = threading.Lock()
MAX_FIRMWARE_WIRES = 3  # the sketch's compile-time limit (SMARIG_N_WIRES)


def firmware_dir() -> Path:
    """The sketch folder: ``$SMARIG_FIRMWARE_DIR`` or ``<repo>/firmware/arduino_mega``."""
    env = os.environ.get("SMARIG_FIRMWARE_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[4] / "firmware" / "arduino_mega"


def _objdir(n_wires: int, max_rate_hz: int) -> str:
    suffix = "" if max_rate_hz == 100 else f"-{max_rate_hz}hz"
    return f"build-mega2560-{n_wires}w{suffix}"


def elf_path(n_wires: int = 2, max_rate_hz: int = 100) -> Path:
    """Where the Makefile puts the ELF of an ``n_wires`` build."""
    return firmware_dir() / _objdir(n_wires, max_rate_hz) / "smarig.elf"


def avr_toolchain_missing() -> list[str]:
    """Names of the AVR build tools that are not installed."""
    missing = [t for t in ("make", "avr-gcc", "avr-g++", "avr-objcopy") if shutil.which(t) is None]
    if not Path("/usr/share/arduino/Arduino.mk").exists():
        missing.append("arduino-mk (/usr/share/arduino/Arduino.mk)")
    if not Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h").exists():
        missing.append("arduino-core-avr")
    return missing


@contextlib.contextmanager
def _file_lock(path: Path):
    """Exclusive lock across processes (two test sessions building at once)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(path, "a+")  # noqa: SIM115 - held for the block
    except OSError:  # no writable cache: no lock, make decides
        yield
        return
    try:
        fcntl.flock(fh, fcntl.LOCK_EX)
        yield
    finally:
        fh.close()


def build_firmware(n_wires: int = 2, max_rate_hz: int = 100, force: bool = False) -> Path:
    """Build the firmware ELF with ``make`` unless it is already newer than the sketch.

    Parameters
    ----------
    n_wires : int
        Compile-time wire count, 1..3.
    max_rate_hz : int
        Upper end of the accepted sample rates (100 for protocol v1; the
        benchmark builds a variant with a higher limit).
    force : bool
        Rebuild even when up to date (make decides what to recompile).

    Returns
    -------
    Path
        The ELF file.
    """
    if not 1 <= n_wires <= MAX_FIRMWARE_WIRES:
        raise AvrSimError(f"firmware build: expected 1..{MAX_FIRMWARE_WIRES} wires, got {n_wires}")
    fw = firmware_dir()
    elf = elf_path(n_wires, max_rate_hz)
    sources = list((fw / "smarig").glob("*")) + [fw / "Makefile"]
    with _BUILD_LOCK, _file_lock(cache_dir() / "firmware-build.lock"):
        if not force and elf.exists():
            newest = max(p.stat().st_mtime for p in sources if p.exists())
            if elf.stat().st_mtime >= newest:
                return elf
        missing = avr_toolchain_missing()
        if missing:
            raise AvrSimError(
                f"building {fw}: expected the AVR toolchain, missing {', '.join(missing)} "
                f"(run scripts/install-avr.sh)"
            )
        cmd = ["make", "-C", str(fw), f"WIRES={n_wires}", f"MAX_RATE_HZ={max_rate_hz}"]
        log.info("building firmware: %s", " ".join(cmd))
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0 or not elf.exists():
            raise AvrSimError(
                f"{' '.join(cmd)} failed (exit {res.returncode}), expected {elf}: "
                f"{(res.stderr or res.stdout).strip()[-2000:]}"
            )
        return elf
