"""A test host session over a pyserial URL (shared by the firmware tests)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import serial

from smarig.protocol import Ack, DeviceReportedError, FrameReader, format_command
from smarig.types import Frame, Hello

try:
    import smarig.transport  # noqa: F401  (registers sim:// and avrsim:// with pyserial)
except ImportError:  # pragma: no cover - transport is another engineer's module
    pass
if "smarig.sim" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("smarig.sim")


@dataclass
class Session:
    """A host talking to a simulated rig by URL; collects what the device sends."""

    port: serial.SerialBase
    reader: FrameReader = field(default_factory=FrameReader)
    frames: list[Frame] = field(default_factory=list)
    acks: list[Ack] = field(default_factory=list)
    errors: list[DeviceReportedError] = field(default_factory=list)
    hellos: list[Hello] = field(default_factory=list)
    log: list[tuple[int, object]] = field(default_factory=list)  # (frames seen before, item)

    def send(self, cmd) -> None:
        self.port.write(cmd if isinstance(cmd, bytes) else format_command(cmd))

    def pump(self) -> list[Frame]:
        """One blocking read; returns the new frames."""
        new = []
        for item in self.reader.feed(self.port.read(max(1, self.port.in_waiting))):
            self.log.append((len(self.frames), item))
            if isinstance(item, Frame):
                self.frames.append(item)
                new.append(item)
            elif isinstance(item, Ack):
                self.acks.append(item)
            elif isinstance(item, DeviceReportedError):
                self.errors.append(item)
            elif isinstance(item, Hello):
                self.hellos.append(item)
        return new

    def run_frames(self, n: int, each: Callable[[Frame], object] | None = None) -> list[Frame]:
        """Read ``n`` more frames; ``each(frame)`` may return a command to send."""
        got: list[Frame] = []
        while len(got) < n:
            for f in self.pump():
                got.append(f)
                if each is not None:
                    cmd = each(f)
                    if cmd is not None:
                        self.send(cmd)
        return got

    def wait_for(self, pred: Callable[[], bool], max_frames: int = 100) -> None:
        start = len(self.frames)
        while not pred():
            self.pump()
            assert len(self.frames) - start <= max_frames, "condition not met in time"


def open_port(url: str, timeout: float = 1.0) -> Session:
    return Session(serial.serial_for_url(url, timeout=timeout))


def close(s: Session) -> None:
    s.port.close()
    bench = getattr(s.port, "bench", None)
    if bench is not None:
        bench.close()
