"""Fixtures of the legacy tests: the stand-in for the thesis's sketch, built with arduino-mk.

The firmware tests (``@pytest.mark.firmware``) build tests/legacy/sketch with make
(incremental, in its build-* folders) and run it in simavr through avrsim://;
they are skipped only when the AVR toolchain or libsimavr is absent.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from smarig.avrsim import avr_toolchain_missing, toolchain_missing

SKETCH = Path(__file__).resolve().parent / "sketch"
_MISSING = avr_toolchain_missing() + toolchain_missing()


def pytest_collection_modifyitems(config, items):  # noqa: ARG001 - pytest hook signature
    if not _MISSING:
        return
    skip = pytest.mark.skip(
        reason=f"AVR toolchain/simavr absent ({', '.join(_MISSING)}); run scripts/install-avr.sh"
    )
    for item in items:
        if "firmware" in item.keywords and "tests/legacy" in str(item.fspath):
            item.add_marker(skip)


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
