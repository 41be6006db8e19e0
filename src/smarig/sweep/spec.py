"""What a sweep varies, and its expansion into points (pure: no runs, no files).

A sweep key is one of three kinds (docs/sweeps.md):

- a **port** parameter of the simulated rig's URL (``ambient``, ``seed``, ``noise``,
  ``settle_s``, ``rate``, ``substep_ms``, ...: the ``sim://`` grammar of
  docs/simulated-rig.md, less ``wires`` and ``realtime``, which the sweep sets);
- a **wire** parameter ``<wire>.<field>``, with ``<wire>`` a name in the recipe's
  ``rig.wires`` and ``<field>`` a :class:`smarig.plant.WireParams` field
  (``sma1.af_c``): that wire is simulated with its preset and the field changed,
  through a preset file (``wires=file:PATH``);
- anything else is a **recipe** key, applied as ``smarig run --set KEY=VALUE``
  (``controller.heating.heat_s_per_wire.sma1``).

Values of ``--grid KEY=VALUES``::

    4,5,6            a list (each item read as YAML: numbers, words, true/false)
    3:6:0.5          start:stop:step, stop included (3, 3.5, ..., 6)
    3:6              start:stop, step 1
    [{a: 1}, {a: 2}] a YAML flow list (for values that contain commas)

Distributions of ``--vary KEY=DIST`` (drawn ``--samples N`` times from one
seeded generator): ``normal(mu,sigma)``, ``uniform(a,b)``.

The points are the product grid x samples x seeds, in that order (the last
key varies fastest); every point has an integer id, its index.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from smarig import yamlkeys
from smarig.errors import SmarigError

#: Port parameters the sweep sets itself (not sweep keys).
RESERVED_PORT_KEYS = ("wires", "realtime")

_DIST = re.compile(r"^\s*(normal|uniform)\s*\(\s*([^,()]+)\s*,\s*([^,()]+)\s*\)\s*$")
_RANGE = re.compile(r"^\s*([-+0-9.eE]+)\s*:\s*([-+0-9.eE]+)\s*(?::\s*([-+0-9.eE]+)\s*)?$")


class SweepError(SmarigError):
    """A sweep specification or sweep directory is not usable (message says where)."""


def port_keys() -> tuple[str, ...]:
    """URL parameters of ``sim://`` a sweep may vary."""
    from smarig.sim.protocol_sim import ACCEPTED

    return tuple(k for k in ACCEPTED if k not in RESERVED_PORT_KEYS)


def wire_fields() -> tuple[str, ...]:
    from dataclasses import fields

    from smarig.plant import WireParams

    return tuple(f.name for f in fields(WireParams) if f.name != "name")


@dataclass(frozen=True)
class Key:
    """One swept key and how it reaches the run.

    Attributes
    ----------
    name : str
        As given on the command line (``ambient``, ``sma1.af_c``, ``controller.heat_s``).
    kind : str
        ``port``, ``wire`` or ``recipe``.
    wire, field : str
        For ``wire`` keys: the recipe's wire name and the WireParams field.
    """

    name: str
    kind: str
    wire: str = ""
    field: str = ""


def classify(name: str, wire_names: Sequence[str]) -> Key:
    """The kind of sweep key ``name`` for a recipe whose wires are ``wire_names``."""
    name = name.strip()
    if not name:
        raise SweepError("sweep key: expected KEY=VALUES with a key, got an empty key")
    if name in RESERVED_PORT_KEYS:
        raise SweepError(
            f"sweep key {name!r}: set by the sweep itself (wires from the recipe, virtual time); "
            "vary a wire's parameters with <wire>.<field>, e.g. sma1.af_c"
        )
    if name in port_keys():
        return Key(name, "port")
    head, _, tail = name.partition(".")
    if head in wire_names and tail and "." not in tail:
        if tail not in wire_fields():
            raise SweepError(
                f"sweep key {name!r}: {tail!r} is not a wire parameter; expected one of "
                f"{', '.join(wire_fields())}"
            )
        return Key(name, "wire", head, tail)
    return Key(name, "recipe")


def _yaml_value(text: str, where: str) -> Any:
    try:
        return yamlkeys.load(text) if text.strip() else ""
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        why = getattr(exc, "problem", None) or str(exc)
        at = f" (column {mark.column + 1})" if mark is not None and "\n" not in text else ""
        raise SweepError(f"{where}: {text!r} is not a value: {why}{at}") from None


def parse_values(text: str, where: str = "--grid") -> list[Any]:
    """The values of ``--grid KEY=VALUES`` (module docstring), in order."""
    t = text.strip()
    if not t:
        raise SweepError(f"{where}: expected values after '=', got nothing")
    if t.startswith("["):
        vals = _yaml_value(t, where)
        if not isinstance(vals, list) or not vals:
            raise SweepError(f"{where}: expected a non-empty YAML list, got {t!r}")
        return vals
    m = _RANGE.match(t)
    if m:
        try:
            start, stop = float(m.group(1)), float(m.group(2))
            step = float(m.group(3)) if m.group(3) is not None else 1.0
        except ValueError:
            raise SweepError(f"{where}: {t!r}: expected start:stop[:step] numbers") from None
        if not step > 0 or not math.isfinite(step):
            raise SweepError(f"{where}: {t!r}: expected a positive step, got {step:g}")
        if stop < start:
            raise SweepError(f"{where}: {t!r}: expected start <= stop")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        if n > 100_000:
            raise SweepError(f"{where}: {t!r} gives {n} values; expected at most 100000")
        integral = all(float(x).is_integer() for x in (start, step)) and "." not in t
        vals_f = [start + i * step for i in range(n)]
        return [int(round(v)) for v in vals_f] if integral else [round(v, 12) for v in vals_f]
    return [_yaml_value(item, where) for item in t.split(",")]


@dataclass(frozen=True)
class Dist:
    """A Monte Carlo distribution of one key."""

    kind: str  # normal | uniform
    a: float
    b: float

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.kind == "normal":
            return rng.normal(self.a, self.b, n)
        return rng.uniform(self.a, self.b, n)

    def __str__(self) -> str:
        return f"{self.kind}({self.a:g},{self.b:g})"


def parse_dist(text: str, where: str = "--vary") -> Dist:
    """``normal(mu,sigma)`` or ``uniform(a,b)``."""
    m = _DIST.match(text)
    if not m:
        raise SweepError(
            f"{where}: {text!r}: expected normal(mu,sigma) or uniform(a,b), e.g. normal(81,1.5)"
        )
    try:
        a, b = float(m.group(2)), float(m.group(3))
    except ValueError:
        raise SweepError(f"{where}: {text!r}: expected numbers inside the brackets") from None
    if m.group(1) == "normal" and not b >= 0:
        raise SweepError(f"{where}: {text!r}: expected sigma >= 0")
    if m.group(1) == "uniform" and not a <= b:
        raise SweepError(f"{where}: {text!r}: expected a <= b")
    return Dist(m.group(1), a, b)


def _split_assignment(text: str, flag: str) -> tuple[str, str]:
    if "=" not in text:
        raise SweepError(f"{flag} {text}: expected KEY=VALUES (e.g. {flag} ambient=18:30:6)")
    key, value = text.split("=", 1)
    return key.strip(), value


@dataclass(frozen=True)
class SweepSpec:
    """The sweep as given: keys with values or distributions, samples and seeds.

    Attributes
    ----------
    grid : tuple of (Key, list)
    vary : tuple of (Key, Dist)
    samples : int
        Monte Carlo draws (1 when nothing is varied).
    seeds : list of int
        ``sim://`` noise seeds; every grid/sample point runs once per seed.
    sample_seed : int
        Seed of the generator the ``--vary`` draws come from.
    """

    grid: tuple[tuple[Key, tuple[Any, ...]], ...]
    vary: tuple[tuple[Key, Dist], ...] = ()
    samples: int = 1
    seeds: tuple[int, ...] = (0,)
    sample_seed: int = 0

    @property
    def keys(self) -> list[Key]:
        """Every swept key in point order (grid, vary), then ``seed``."""
        return [k for k, _ in self.grid] + [k for k, _ in self.vary] + [Key("seed", "port")]

    @property
    def n_points(self) -> int:
        n = 1
        for _, vals in self.grid:
            n *= len(vals)
        return n * (self.samples if self.vary else 1) * len(self.seeds)

    def points(self) -> Iterator[dict[str, Any]]:
        """The expanded points, ``{key: value}`` each (``seed`` included), in id order.

        The ``--vary`` draws are made once per key (``samples`` values from one
        generator seeded with ``sample_seed``, keys in order): the same command
        gives the same points."""
        rng = np.random.default_rng(self.sample_seed)
        draws = [[float(v) for v in d.draw(rng, self.samples)] for _, d in self.vary]
        samples = range(self.samples) if self.vary else range(1)
        grid_vals = [vals for _, vals in self.grid]
        for combo in itertools.product(*grid_vals):
            for s in samples:
                for seed in self.seeds:
                    p = {k.name: v for (k, _), v in zip(self.grid, combo, strict=True)}
                    for (k, _), d in zip(self.vary, draws, strict=True):
                        p[k.name] = round(d[s], 9)
                    p["seed"] = int(seed)
                    yield p

    def describe(self) -> dict[str, Any]:
        """JSON-able description (sweep.json)."""
        return {
            "grid": {k.name: {"kind": k.kind, "values": list(v)} for k, v in self.grid},
            "vary": {k.name: {"kind": k.kind, "dist": str(d)} for k, d in self.vary},
            "samples": self.samples,
            "seeds": list(self.seeds),
            "sample_seed": self.sample_seed,
            "n_points": self.n_points,
        }


def _no_repeats(vals: Sequence[Any], where: str) -> None:
    """A value given twice would run the same points twice (the simulated rig is
    deterministic): refused, as a seed given twice is. 22 and 22.0 are the same value;
    true and 1 are not (YAML tells them apart). One pass over a set, so a range of
    100 000 values costs nothing."""

    def key(x: Any) -> tuple[str, Any]:
        if isinstance(x, bool):
            return ("bool", x)
        if isinstance(x, (int, float)):
            return ("number", float(x))
        return ("value", json.dumps(x, sort_keys=True, default=str))

    seen: set[tuple[str, Any]] = set()
    for x in vals:
        k = key(x)
        if k in seen:
            raise SweepError(f"{where}: the value {json.dumps(x, default=str)} is given twice")
        seen.add(k)


def build_spec(
    grid: Sequence[str],
    vary: Sequence[str],
    wire_names: Sequence[str],
    samples: int | None = None,
    seeds: str | None = None,
    sample_seed: int = 0,
) -> SweepSpec:
    """Parse the command-line form (``--grid``, ``--vary``, ``--samples``, ``--seeds``)."""
    seen: set[str] = set()
    g: list[tuple[Key, tuple[Any, ...]]] = []
    for text in grid:
        name, values = _split_assignment(text, "--grid")
        if name == "seed":
            raise SweepError("--grid seed=...: give seeds with --seeds VALUES")
        if name in seen:
            raise SweepError(f"--grid {name}: key given twice")
        seen.add(name)
        vals_g = parse_values(values, f"--grid {name}")
        _no_repeats(vals_g, f"--grid {name}")
        g.append((classify(name, wire_names), tuple(vals_g)))
    v: list[tuple[Key, Dist]] = []
    for text in vary:
        name, dist = _split_assignment(text, "--vary")
        if name == "seed":
            raise SweepError("--vary seed=...: give seeds with --seeds VALUES")
        if name in seen:
            raise SweepError(f"--vary {name}: key already swept")
        seen.add(name)
        v.append((classify(name, wire_names), parse_dist(dist, f"--vary {name}")))
    if v and samples is None:
        raise SweepError("--vary needs --samples N (how many draws)")
    if samples is not None and samples < 1:
        raise SweepError(f"--samples: expected a positive number, got {samples}")
    if samples is not None and not v:
        raise SweepError("--samples given without --vary: nothing to draw")
    seed_list: tuple[int, ...] = (0,)
    if seeds is not None:
        vals = parse_values(seeds, "--seeds")
        if not all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**32 for s in vals):
            raise SweepError(f"--seeds {seeds}: expected integers 0..4294967295, got {vals}")
        if len(set(vals)) != len(vals):
            raise SweepError(f"--seeds {seeds}: a seed is given twice")
        seed_list = tuple(int(s) for s in vals)
    return SweepSpec(tuple(g), tuple(v), samples or 1, seed_list, sample_seed)


def override_text(key: str, value: Any) -> str:
    """``KEY=VALUE`` for :func:`smarig.recipe.load_recipe`'s overrides (value as YAML/JSON)."""
    return f"{key}={json.dumps(value)}"
