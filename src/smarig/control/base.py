"""What every controller sees and returns (controllers are pure: no I/O, no clock; docs/architecture.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from smarig.types import PWM_MAX, SUPPLY_V, quick_init

__all__ = ["PWM_MAX", "SUPPLY_V", "Controller", "Output", "Sample", "duty_to_volts", "volts_to_duty"]


def volts_to_duty(volts: float, supply_v: float = SUPPLY_V) -> int:
    """Heating voltage (PWM average of the supply, thesis eq. 4-7) to a PWM count."""
    return int(round(max(0.0, min(1.0, volts / supply_v)) * PWM_MAX))


def duty_to_volts(duty: float, supply_v: float = SUPPLY_V) -> float:
    """PWM count to the thesis's heating voltage, ``V = 5 PWM / 255`` (eq. 4-7)."""
    return supply_v * duty / PWM_MAX


@quick_init
@dataclass(frozen=True, slots=True)
class Sample:
    """Derived signals of one frame, the input of a controller.

    Attributes
    ----------
    t_s : float, s
        Device time since the first frame of the run.
    r_ohm : tuple of float, ohm
        Filtered resistance of each wire (nan when not measurable).
    r_raw_ohm : tuple of float, ohm
        Unfiltered resistance of each wire.
    disp_mm : float, mm
        Output displacement (sum of wire contractions), zeroed at run start.
    force_n : float, N
        Load-cell force.
    duties : tuple of int
        Duties the device reports as applied.
    """

    t_s: float
    r_ohm: tuple[float, ...]
    r_raw_ohm: tuple[float, ...]
    disp_mm: float
    force_n: float
    duties: tuple[int, ...]


@quick_init
@dataclass(frozen=True, slots=True)
class Output:
    """A controller's answer to one sample.

    Attributes
    ----------
    duties : tuple of int
        PWM duty per wire, 0..255.
    states : tuple of str
        State label per wire (recorded in ``<wire>_state``).
    state : str
        Overall controller state (recorded in ``state``).
    r_ref_ohm : tuple of float or None
        Resistance reference per wire, None when the wire is not
        resistance-controlled.
    ref_mm : float or None
        Displacement reference, None when there is none.
    done : bool
        The controller has finished its programme; the runner ends the run.
    extra : tuple
        Values of the controller's ``extra_columns`` (a class attribute, names of
        additional frames.csv columns after the standard ones), in that order.
    """

    duties: tuple[int, ...]
    states: tuple[str, ...]
    state: str
    r_ref_ohm: tuple[float | None, ...] = ()
    ref_mm: float | None = None
    done: bool = False
    extra: tuple = ()


class Controller(Protocol):
    """A pure controller: one sample in, one output out."""

    n_wires: int

    def update(self, sample: Sample) -> Output: ...

    def events(self) -> list[dict]:
        """Heating/release events so far (for analysis): dicts with wire, kind, t_s."""
        ...
