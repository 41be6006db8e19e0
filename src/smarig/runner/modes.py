"""Run modes: recipe controller section -> pure controller object.

A mode registers a builder with :func:`register_mode`; its recipe schema is
registered in :mod:`smarig.recipe.schema` with ``register_controller``.
"""

from __future__ import annotations

from collections.abc import Callable

from smarig.control import BinaryController, BinaryPlan, Controller, ProfileController
from smarig.control.waveform import build
from smarig.errors import RecipeError
from smarig.recipe import LoadedRecipe

Builder = Callable[[LoadedRecipe], Controller]
_BUILDERS: dict[str, Builder] = {}


def register_mode(name: str) -> Callable[[Builder], Builder]:
    def deco(fn: Builder) -> Builder:
        _BUILDERS[name] = fn
        return fn

    return deco


def build_controller(loaded: LoadedRecipe) -> Controller:
    try:
        builder = _BUILDERS[loaded.mode]
    except KeyError:
        raise RecipeError(
            f"mode {loaded.mode!r} has no controller (known: {', '.join(sorted(_BUILDERS))})"
        ) from None
    return builder(loaded)


def known_run_modes() -> list[str]:
    return sorted(_BUILDERS)


def _selected(loaded: LoadedRecipe, chosen: list[str] | None) -> list[bool]:
    names = loaded.recipe.wire_names()
    return [chosen is None or n in chosen for n in names]


@register_mode("binary")
def _binary(loaded: LoadedRecipe) -> Controller:
    c = loaded.controller
    plans: list[BinaryPlan | None] = []
    for name, on in zip(loaded.recipe.wire_names(), _selected(loaded, c.wires), strict=True):  # type: ignore[attr-defined]
        if not on:
            plans.append(None)
            continue
        plans.append(
            BinaryPlan(
                heat_start_s=c.heat_start_s,  # type: ignore[attr-defined]
                heat_s=c.heat_s_per_wire.get(name, c.heat_s),  # type: ignore[attr-defined]
                volts=c.volts,  # type: ignore[attr-defined]
                period_s=c.period_s,  # type: ignore[attr-defined]
                cycles=c.cycles,  # type: ignore[attr-defined]
            )
        )
    return BinaryController(tuple(plans))


@register_mode("profile")
def _profile(loaded: LoadedRecipe) -> Controller:
    c = loaded.controller
    w = build([s.model_dump() for s in c.segments], start_s=c.start_s)  # type: ignore[attr-defined]
    waves = tuple(w if on else None for on in _selected(loaded, c.wires))  # type: ignore[attr-defined]
    return ProfileController(waves)

import smarig.runner.closed_loop  # noqa: E402,F401
