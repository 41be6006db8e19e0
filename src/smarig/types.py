"""Small value types and constants shared by every layer: frames, flags, the hello reply,
the PWM full scale and the heating supply.

These are the decoded form of the wire protocol (docs/protocol.md). They carry
raw ADC counts only; calibration to volts, ohm, mm and N lives in
:mod:`smarig.signal`.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

_T = TypeVar("_T")


def quick_init(cls: type) -> type:
    """Give a frozen, slotted dataclass an ``__init__`` that sets its slots directly.

    The ``__init__`` a frozen dataclass gets calls ``object.__setattr__`` once per field,
    which is slow; the per-frame types (a controller's sample and output, a processed
    frame) are built for every frame of every run. The replacement takes the same
    arguments (same names, order and defaults, positional or keyword) and stores them
    through the slots' descriptors; the class stays frozen. Fields with a
    ``default_factory`` or ``init=False``, and a ``__post_init__``, are not supported.
    """
    import dataclasses

    params, body, ns = [], [], {}
    for k, f in enumerate(dataclasses.fields(cls)):  # type: ignore[arg-type]
        if not f.init or f.default_factory is not dataclasses.MISSING:
            raise TypeError(f"quick_init: {cls.__name__}.{f.name}: a default_factory or init=False")
        if f.default is dataclasses.MISSING:
            params.append(f.name)
        else:
            ns[f"_d{k}"] = f.default
            params.append(f"{f.name}=_d{k}")
        ns[f"_s{k}"] = cls.__dict__[f.name].__set__
        body.append(f"    _s{k}(self, {f.name})")
    if hasattr(cls, "__post_init__"):
        raise TypeError(f"quick_init: {cls.__name__} has a __post_init__")
    src = f"def __init__(self, {', '.join(params)}):\n" + "\n".join(body or ["    pass"])
    exec(src, ns)  # noqa: S102 - generated as dataclasses generates its own __init__
    init = ns["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__doc__ = cls.__dict__["__init__"].__doc__
    cls.__init__ = init  # type: ignore[misc]
    return cls


def fast_new(cls: type[_T]) -> Callable[..., _T]:
    """A constructor of the frozen, slotted dataclass ``cls`` for the per-frame hot paths,
    about twice as fast as ``cls(...)`` even with :func:`quick_init`.

    It takes the arguments of ``cls(...)`` (same names, order and defaults) and builds
    the instance as an object of a plain class with the same slots, whose attribute
    stores are Python's fastest, then gives it its class (``__class__`` assignment between
    classes of the same slot layout): the result is a ``cls`` like any other, frozen
    from then on. Without a default factory, ``init=False`` field or ``__post_init__``
    (as :func:`quick_init`); a class whose layout does not allow it gets ``cls`` itself.
    """
    import dataclasses

    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    names = tuple(f.name for f in fields)
    if getattr(cls, "__slots__", None) != names or hasattr(cls, "__post_init__") or any(
            not f.init or f.default_factory is not dataclasses.MISSING for f in fields):
        return cls
    twin = type(f"_{cls.__name__}Fields", (), {"__slots__": names})
    params: list[str] = []
    ns: dict[str, Any] = {"_new": object.__new__, "_twin": twin, "_cls": cls}
    for k, f in enumerate(fields):
        if f.default is dataclasses.MISSING:
            params.append(f.name)
        else:
            ns[f"_d{k}"] = f.default
            params.append(f"{f.name}=_d{k}")
    body = ["    o = _new(_twin)", *(f"    o.{n} = {n}" for n in names), "    o.__class__ = _cls",
            "    return o"]
    src = f"def new_{cls.__name__}({', '.join(params)}):\n" + "\n".join(body)
    exec(src, ns)  # noqa: S102 - generated as quick_init's __init__
    make: Callable[..., _T] = ns[f"new_{cls.__name__}"]
    try:
        probe = make(*[f"x{k}" for k in range(len(names))])
    except TypeError:  # a layout __class__ assignment refuses
        return cls
    if type(probe) is not cls:
        return cls
    return make


PWM_MAX = 255
"""PWM full scale: duty 255 keeps the MOSFET on (``analogWrite`` on the Mega's 8-bit timers)."""

SUPPLY_V = 5.0
"""Heating supply, V: the thesis's heating voltage is ``SUPPLY_V * duty / PWM_MAX`` (eq. 4-7)."""


class Flags(enum.IntFlag):
    """Status bits of a device frame (docs/protocol.md, "Flags")."""

    NONE = 0
    WATCHDOG = 1  # duties were zeroed by the watchdog; stays set until a new valid D command
    PULSE = 2  # the taps of this frame were read during a measurement pulse (MOSFET fully on)
    BOOT = 4  # first frame after a reset / power-up (seq is 0)
    CMD_ERROR = 8  # a command line was rejected since the previous frame
    OVERRUN = 16  # the previous sample missed its tick, or the UART queue was full


@dataclass(frozen=True, slots=True)
class Frame:
    """One sample from the device, in raw ADC counts.

    Attributes
    ----------
    seq : int
        Sample counter since reset (0 on the first frame after a reset).
        Legacy frames have no counter; the reader numbers them.
    t_ms : int
        Device clock at the sample tick, ms since reset.
    flags : Flags
        Status bits.
    taps : tuple of (v1, v2, v3) count triples, one per wire.
    disp : int
        Laser displacement sensor, ADC counts.
    load : int
        Load-cell amplifier, ADC counts.
    duties : tuple of int
        PWM duties (0..255) in effect when the frame was sent, one per wire.
    """

    seq: int
    t_ms: int
    flags: Flags
    taps: tuple[tuple[int, int, int], ...]
    disp: int
    load: int
    duties: tuple[int, ...]

    @property
    def n_wires(self) -> int:
        return len(self.taps)


@dataclass(frozen=True, slots=True)
class Hello:
    """The device's answer to the ``H`` command."""

    firmware: str
    firmware_version: str
    protocol_version: int
    n_wires: int
    rate_hz: int
    watchdog_ms: int
    pulse: bool
    pulse_us: int
    pins: dict[str, str] = field(default_factory=dict)
    legacy: bool = False  # True for the thesis's original sketch (no hello; synthesised by the host)
