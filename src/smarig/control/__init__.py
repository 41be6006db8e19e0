"""Pure controllers: one Sample in, one Output out; no ports, files or clocks."""

from smarig.control.base import Controller, Output, Sample, duty_to_volts, volts_to_duty
from smarig.control.binary import BinaryController, BinaryPlan
from smarig.control.pi import PIGains, PILoop
from smarig.control.profile import ProfileController
from smarig.control.waveform import Waveform
from smarig.types import PWM_MAX

__all__ = [
    "PWM_MAX",
    "BinaryController",
    "BinaryPlan",
    "Controller",
    "Output",
    "PIGains",
    "PILoop",
    "ProfileController",
    "Sample",
    "Waveform",
    "duty_to_volts",
    "volts_to_duty",
]
