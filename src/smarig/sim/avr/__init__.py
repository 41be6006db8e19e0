"""Firmware in the loop: the real Arduino Mega firmware in simavr against the plant model.

- :mod:`._lib`: compiles the C harness (``harness.c``, libsimavr) at run time, ctypes binding.
- :mod:`.firmware`: locates and builds the firmware ELF (arduino-mk).
- :mod:`.machine`: :class:`AvrMachine`, a simulated ATmega2560 with the smarig pin map.
- :mod:`.loop`: :class:`FirmwareInTheLoop`, the machine coupled to a plant.

The pyserial URL ``avrsim://`` (:mod:`smarig.sim.protocol_avrsim`) puts
the host on its UART. See docs/firmware.md.
"""

from smarig.sim.avr._lib import AvrSimError, build_library, toolchain_missing
from smarig.sim.avr.firmware import avr_toolchain_missing, build_firmware, elf_path, firmware_dir
from smarig.sim.avr.loop import FirmwareInTheLoop
from smarig.sim.avr.machine import F_CPU, MEGA_WIRES, AvrMachine, RunStop, millivolts_for_count

__all__ = [
    "F_CPU",
    "MEGA_WIRES",
    "AvrMachine",
    "AvrSimError",
    "FirmwareInTheLoop",
    "RunStop",
    "avr_toolchain_missing",
    "build_firmware",
    "build_library",
    "elf_path",
    "firmware_dir",
    "millivolts_for_count",
    "toolchain_missing",
]
