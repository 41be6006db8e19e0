"""Errors raised by smarig. Every message says what was expected, what came, and where."""

from __future__ import annotations


class SmarigError(Exception):
    """Base class of every error smarig raises on purpose."""


class ProtocolError(SmarigError):
    """A line from or to the device does not follow docs/protocol.md."""


class RecipeError(SmarigError):
    """A recipe file or override is invalid (message names file and key path)."""


class TransportError(SmarigError):
    """The serial port could not be opened, vanished, or stopped answering."""


class DeviceError(SmarigError):
    """The device answered, but not as a smarig rig should (wrong hello, version)."""


class InterlockTripped(SmarigError):
    """A safety interlock stopped the run (message names the interlock and the numbers)."""


class AnalysisError(SmarigError):
    """A run cannot be analysed as asked (message says why)."""


class PlantError(SmarigError):
    """Invalid plant parameters or preset name."""
