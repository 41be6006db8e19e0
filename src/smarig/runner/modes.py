"""Run modes: recipe controller section -> pure controller object.

A mode is registered with :func:`register_mode` as its name, the pydantic class of
its recipe ``controller`` section (registered for validation in
:mod:`smarig.recipe.schema` with ``register_controller``) and a builder that
receives that section already typed, with the loaded recipe for the rest (wire
names, the recipe's own path):

    register_mode("binary", BinaryCfg, build_binary)   # build_binary(c: BinaryCfg, loaded)

Every shipped mode is registered here, at import (``commission.modes`` adds the
commissioning ones the same way).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from pydantic import BaseModel

from smarig.control import BinaryController, BinaryPlan, Controller, ProfileController
from smarig.control.waveform import build
from smarig.errors import RecipeError
from smarig.recipe import LoadedRecipe
from smarig.recipe.closed_loop import DisplacementCfg, PRDFCCfg, PRFCCfg, TrackingCfg
from smarig.recipe.schema import BinaryCfg, ProfileCfg
from smarig.runner.closed_loop import (
    build_displacement,
    build_prdfc,
    build_prfc,
    build_tracking,
)

C = TypeVar("C", bound=BaseModel)


@dataclass(frozen=True)
class Mode(Generic[C]):
    """A registered run mode: its controller section's class and its builder."""

    name: str
    cfg: type[C]
    build: Callable[[C, LoadedRecipe], Controller]


_MODES: dict[str, Mode[Any]] = {}


def register_mode(name: str, cfg: type[C], build: Callable[[C, LoadedRecipe], Controller]) -> None:
    """Register run mode ``name``: ``build(cfg_instance, loaded)`` makes its controller."""
    _MODES[name] = Mode(name, cfg, build)


def build_controller(loaded: LoadedRecipe) -> Controller:
    """The controller of a loaded recipe's mode, from its typed controller section."""
    try:
        mode = _MODES[loaded.mode]
    except KeyError:
        raise RecipeError(
            f"mode {loaded.mode!r} has no controller (known: {', '.join(sorted(_MODES))})"
        ) from None
    c = loaded.controller
    if not isinstance(c, mode.cfg):
        raise RecipeError(
            f"mode {loaded.mode!r}: the controller section is a {type(c).__name__}, "
            f"expected a {mode.cfg.__name__}"
        )
    return mode.build(c, loaded)


def known_run_modes() -> list[str]:
    return sorted(_MODES)


def _selected(loaded: LoadedRecipe, chosen: list[str] | None) -> list[bool]:
    names = loaded.recipe.wire_names()
    return [chosen is None or n in chosen for n in names]


def build_binary(c: BinaryCfg, loaded: LoadedRecipe) -> Controller:
    plans: list[BinaryPlan | None] = []
    for name, on in zip(loaded.recipe.wire_names(), _selected(loaded, c.wires), strict=True):
        if not on:
            plans.append(None)
            continue
        plans.append(
            BinaryPlan(
                heat_start_s=c.heat_start_s,
                heat_s=c.heat_s_per_wire.get(name, c.heat_s),
                volts=c.volts,
                period_s=c.period_s,
                cycles=c.cycles,
            )
        )
    return BinaryController(tuple(plans))


def build_profile(c: ProfileCfg, loaded: LoadedRecipe) -> Controller:
    w = build([s.model_dump() for s in c.segments], start_s=c.start_s)
    waves = tuple(w if on else None for on in _selected(loaded, c.wires))
    return ProfileController(waves)


register_mode("binary", BinaryCfg, build_binary)
register_mode("profile", ProfileCfg, build_profile)
register_mode("prfc", PRFCCfg, build_prfc)
register_mode("displacement", DisplacementCfg, build_displacement)
register_mode("prdfc", PRDFCCfg, build_prdfc)
register_mode("tracking", TrackingCfg, build_tracking)
