"""Fixtures of the firmware-in-the-loop tests: the built ELF and avrsim:// sessions.

The tests build the firmware themselves (make) when it is not built, and are
skipped only when the AVR toolchain or libsimavr is really absent
(scripts/install-avr.sh installs both).
"""

from __future__ import annotations

import pytest
from fwsession import Session, close, open_port

from smarig.sim.avr import avr_toolchain_missing, build_firmware, toolchain_missing

_MISSING = avr_toolchain_missing() + toolchain_missing()


def pytest_collection_modifyitems(config, items):  # noqa: ARG001 - pytest hook signature
    if not _MISSING:
        return
    skip = pytest.mark.skip(
        reason=f"AVR toolchain/simavr absent ({', '.join(_MISSING)}); run scripts/install-avr.sh"
    )
    for item in items:
        if "firmware" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def elf2():
    return build_firmware(2)


@pytest.fixture(scope="session")
def elf1():
    return build_firmware(1)


@pytest.fixture
def open_session():
    sessions = []

    def make(url: str) -> Session:
        s = open_port(url)
        sessions.append(s)
        return s

    yield make
    for s in sessions:
        close(s)
