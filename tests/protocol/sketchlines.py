"""Lines shaped as the thesis's sketch prints them, from the readings it takes.

The sketch adds three readings of each tap to an accumulator that it never
clears and divides it by 3; it prints the accumulators, the clock, the
displacement, the command string it received in that pass (commas and all)
and the load. :class:`SketchPrinter` does the same for given readings.
"""

from __future__ import annotations

from smarig.protocol.legacy import format_legacy_line


class SketchPrinter:
    """The sketch's print side: accumulators from zero (a board just reset)."""

    def __init__(self) -> None:
        self.acc = [[0, 0, 0] for _ in range(3)]

    def line(
        self,
        readings: list[tuple[int, int, int]],
        millis: int,
        echo: bytes = b"",
        disp: int = 300,
        load: int = 86,
    ) -> bytes:
        """One line; ``readings[c]`` is channel c's (v1, v2, v3), read three times alike."""
        for c in range(3):
            r = readings[c] if c < len(readings) else (0, 0, 0)
            for j in range(3):
                self.acc[c][j] = (self.acc[c][j] + 3 * r[j]) // 3
        return format_legacy_line(self.acc, millis, disp, echo, load)


def wire_readings(i: int) -> list[tuple[int, int, int]]:
    """Plausible readings of channel 0 (a wire with current), sample ``i``."""
    return [(1000 - i % 7, 450 + i % 5, 30 + i % 3), (0, 0, 0), (0, 0, 0)]
