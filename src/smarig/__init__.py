"""smarig: bench control for shape-memory-alloy (SMA) wire actuators."""

__version__ = "0.1.0"
