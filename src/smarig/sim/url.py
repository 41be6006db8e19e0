"""Query-string parsing for the simulated rigs' pyserial URLs.

Shared by ``sim://`` (:mod:`smarig.sim.protocol_sim`) and
``avrsim://``. A URL has the form::

    <scheme>://[?key=value[&key=value...]]

Every key must be one of the accepted parameters, at most once, with a value
its converter accepts; missing keys take their defaults. Errors repeat the
expected form and list every accepted parameter, e.g.::

    sim://?wirez=sma1: unknown parameter 'wirez'; expected
    sim://[?key=value&...] with keys: wires=<names, comma separated> (default sma1,sma2), ...

Example
-------
>>> from smarig.sim.url import Param, parse_query, boolean, int_range
>>> accepted = {"seed": Param(int_range(0, 2**32 - 1), 0, "<integer 0..4294967295>"),
...             "noise": Param(boolean, True, "<0 or 1>")}
>>> parse_query("sim://?seed=3", "sim", accepted)
{'seed': 3, 'noise': True}
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qsl, urlsplit

from smarig.errors import SmarigError

__all__ = [
    "Param",
    "UrlError",
    "boolean",
    "choice",
    "float_range",
    "int_range",
    "name_list",
    "optional",
    "parse_query",
]


class UrlError(SmarigError, ValueError):
    """A simulated-rig URL does not follow its grammar (message lists the accepted form)."""


@dataclass(frozen=True)
class Param:
    """One accepted URL parameter.

    Attributes
    ----------
    convert : callable
        ``convert(text) -> value``; raises ``ValueError`` with a short reason
        when the text is not acceptable.
    default : Any
        Value used when the key is absent (not passed through ``convert``).
    form : str
        The expected form, shown in error messages, e.g. ``"<0 or 1>"``.
    """

    convert: Callable[[str], Any]
    default: Any
    form: str


def _describe(scheme: str, accepted: Mapping[str, Param]) -> str:
    keys = ", ".join(
        f"{key}={p.form} (default {_show_default(p.default)})" for key, p in accepted.items()
    )
    return f"expected {scheme}://[?key=value&...] with keys: {keys}"


def _show_default(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, (tuple, list)):
        return ",".join(str(v) for v in value)
    return str(value)


def parse_query(url: str, scheme: str, accepted: Mapping[str, Param]) -> dict[str, Any]:
    """Parse ``<scheme>://?k=v&...`` into a dict of converted values.

    Parameters
    ----------
    url : str
        The full URL, e.g. ``"sim://?wires=sma1&seed=2"``.
    scheme : str
        Expected scheme without ``://``, e.g. ``"sim"``.
    accepted : mapping of str to Param
        The accepted keys, in the order they are listed in error messages.

    Returns
    -------
    dict
        One entry per accepted key (given or default), in ``accepted`` order.

    Raises
    ------
    UrlError
        Wrong scheme, a host or path part, an unknown or repeated key, or a
        value its converter rejects. The message names the offending part and
        lists every accepted key with its form and default.
    """
    parts = urlsplit(url)
    if parts.scheme.lower() != scheme.lower():
        raise UrlError(
            f"{url}: not a {scheme}:// URL (scheme {parts.scheme!r}); {_describe(scheme, accepted)}"
        )
    if parts.netloc or parts.path not in ("", "/") or parts.fragment:
        extra = parts.netloc + parts.path + (("#" + parts.fragment) if parts.fragment else "")
        raise UrlError(
            f"{url}: unexpected {extra!r} after {scheme}:// (put options after '?'); "
            f"{_describe(scheme, accepted)}"
        )
    try:
        pairs = parse_qsl(parts.query, keep_blank_values=True, strict_parsing=bool(parts.query))
    except ValueError as exc:
        raise UrlError(f"{url}: malformed query ({exc}); {_describe(scheme, accepted)}") from None
    values: dict[str, Any] = {}
    for key, text in pairs:
        if key not in accepted:
            raise UrlError(f"{url}: unknown parameter {key!r}; {_describe(scheme, accepted)}")
        if key in values:
            raise UrlError(f"{url}: parameter {key!r} given twice; {_describe(scheme, accepted)}")
        param = accepted[key]
        try:
            values[key] = param.convert(text)
        except ValueError as exc:
            raise UrlError(
                f"{url}: bad value {key}={text!r}: expected {key}={param.form} ({exc}); "
                f"{_describe(scheme, accepted)}"
            ) from None
    return {key: values.get(key, p.default) for key, p in accepted.items()}


# ----------------------------------------------------------------- converters


def boolean(text: str) -> bool:
    """``"0"``/``"1"`` (also ``false``/``true``, ``no``/``yes``, ``off``/``on``) to bool."""
    t = text.strip().lower()
    if t in ("1", "true", "yes", "on"):
        return True
    if t in ("0", "false", "no", "off"):
        return False
    raise ValueError(f"not 0 or 1: {text!r}")


def int_range(lo: int, hi: int) -> Callable[[str], int]:
    """Converter to an int in ``[lo, hi]``."""

    def convert(text: str) -> int:
        try:
            value = int(text.strip(), 10)
        except ValueError:
            raise ValueError(f"not an integer: {text!r}") from None
        if not lo <= value <= hi:
            raise ValueError(f"{value} outside {lo}..{hi}")
        return value

    return convert


def float_range(lo: float, hi: float) -> Callable[[str], float]:
    """Converter to a finite float in ``[lo, hi]``."""

    def convert(text: str) -> float:
        try:
            value = float(text.strip())
        except ValueError:
            raise ValueError(f"not a number: {text!r}") from None
        if not math.isfinite(value) or not lo <= value <= hi:
            raise ValueError(f"{value} outside {lo:g}..{hi:g}")
        return value

    return convert


def choice(options: Sequence[str]) -> Callable[[str], str]:
    """Converter accepting one of ``options`` (case-insensitive, returned lower-case)."""
    allowed = tuple(o.lower() for o in options)

    def convert(text: str) -> str:
        t = text.strip().lower()
        if t not in allowed:
            raise ValueError(f"{text!r} is not one of {', '.join(allowed)}")
        return t

    return convert


def name_list(text: str) -> tuple[str, ...]:
    """Comma-separated, non-empty names to a tuple of stripped strings."""
    names = tuple(n.strip() for n in text.split(","))
    if not names or any(not n for n in names):
        raise ValueError(f"empty name in {text!r}")
    return names


def optional(convert: Callable[[str], Any]) -> Callable[[str], Any]:
    """Wrap ``convert`` so that an empty value or ``none`` gives ``None``."""

    def wrapped(text: str) -> Any:
        if text.strip().lower() in ("", "none"):
            return None
        return convert(text)

    return wrapped


#: The options both simulated boards take (``sim://`` and ``avrsim://``), in the order
#: their help lists them: the rig's air and noise, then how the device runs.
PLANT_PARAMS: dict[str, Param] = {
    "ambient": Param(optional(float_range(-40.0, 150.0)), None, "<°C, -40..150>"),
    "seed": Param(int_range(0, 2**32 - 1), 0, "<integer 0..4294967295>"),
    "noise": Param(boolean, True, "<0 or 1>"),
}
DEVICE_PARAMS: dict[str, Param] = {
    "realtime": Param(boolean, False, "<0 or 1>"),
    "vanish_s": Param(optional(float_range(0.0, 1e9)), None, "<seconds of device time>"),
    "settle_s": Param(float_range(0.0, 3600.0), 90.0, "<s, 0..3600>"),
}
