"""Calibration from raw counts to physical units, resistance and streaming filters."""

from smarig.signal.calibration import Calibration, WireCalibration
from smarig.signal.filters import StreamingButter

__all__ = ["Calibration", "WireCalibration", "StreamingButter"]
