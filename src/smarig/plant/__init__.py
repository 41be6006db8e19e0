"""Simulated SMA rig: thermal, phase kinetics, resistance, mechanics, circuit and sensors.

Pure and deterministic (no I/O, no wall clock; seeded noise). Public API::

    from smarig.plant import Rig, RigParams, WireParams, preset, PRESETS

    rig = Rig.from_presets(["sma1", "sma2"], ambient_c=24.0, seed=1, noise=True)
    rig.step(0.05, [1.0, 0.0])            # duties: mean MOSFET on-fraction per wire
    rig.taps_volts(0, mosfet_on=True)     # (v1, v2, v3), V
    rig.displacement_volts(); rig.load_volts(); rig.adc(2.5); rig.truth()
    tap_counts(rig, 0, mosfet_on=True)  # (v1, v2, v3) counts, as the firmware reads them

See docs/simulator.md for the equations, the model choices and the calibration.
"""

from smarig.plant.params import (
    PRESETS,
    RIG_PRESETS,
    RigParams,
    WireParams,
    load_preset_file,
    preset,
    rig_preset,
    wire_to_dict,
)
from smarig.plant.rig import Rig, RigTruth
from smarig.plant.sensors import tap_counts

__all__ = [
    "PRESETS",
    "RIG_PRESETS",
    "Rig",
    "RigParams",
    "RigTruth",
    "WireParams",
    "load_preset_file",
    "preset",
    "rig_preset",
    "tap_counts",
    "wire_to_dict",
]
