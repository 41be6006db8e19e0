"""Checks of a whole recipe that the per-section schemas cannot make alone, so that
``smarig validate`` rejects what ``smarig run`` would reject (or end uselessly):

- a wire preset the simulated rig does not know (``rig.wires[i].preset``);
- a binary heating pulse at full power that reaches the full-power interlock
  (``controller.heat_s`` against ``interlocks.max_full_power_s``);
- a run length of 0 s or less (``--duration``);

and warns (:func:`recipe_warnings`) about a run that ends before its heating
starts;

plus "did you mean" suggestions for unknown keys (:func:`suggest_key`), and the
location of an error with pydantic's union tags taken out (:func:`strip_union_tags`).
"""

from __future__ import annotations

import difflib
import types
import typing
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from smarig.errors import RecipeError
from smarig.types import PWM_MAX, SUPPLY_V


def suggest_key(model: type[BaseModel] | None, loc: tuple, overridden: bool = False) -> str:
    """``" (did you mean 'heat_s'?)"`` for an unknown key at ``loc`` under ``model``, or "".

    ``loc`` is pydantic's, union tags included (:func:`strip_union_tags`): the key is
    looked up among the fields of the union member the tag names.
    """
    _, node = _walk(model, loc)
    if not loc or not (isinstance(node, type) and issubclass(node, BaseModel)):
        return ""
    last = loc[-1]
    if not isinstance(last, str):
        return ""
    close = difflib.get_close_matches(last, list(node.model_fields), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _union_members(tp: Any) -> dict[str, type[BaseModel]]:
    """``{tag: model}`` of the ``kind``-tagged union inside ``tp`` (through ``Annotated``,
    ``list``, ``tuple``, ``dict`` and ``| None``), or ``{}`` when ``tp`` holds no such union."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is typing.Annotated:
        return _union_members(args[0])
    if origin in (list, tuple):
        return _union_members(args[0]) if args else {}
    if origin is dict:
        return _union_members(args[1]) if len(args) == 2 else {}
    if origin in (typing.Union, types.UnionType):
        out: dict[str, type[BaseModel]] = {}
        for a in args:
            if isinstance(a, type) and issubclass(a, BaseModel):
                f = a.model_fields.get("kind")
                if f is not None and typing.get_origin(f.annotation) is typing.Literal:
                    for tag in typing.get_args(f.annotation):
                        out[str(tag)] = a
            else:
                out.update(_union_members(a))
        return out if len(out) > 1 else {}
    return {}


def strip_union_tags(model: type[BaseModel] | None, loc: tuple) -> tuple:
    """``loc`` of a validation error under ``model`` without the tags pydantic inserts.

    An error inside a member of a tagged union (a profile segment: ``kind: ramp``)
    carries the member's tag after the field, as in ``('segments', 0, 'ramp',
    'slope_v_s')``; the recipe's key is ``segments[0].slope_v_s``. Only a tag at
    the place of a union is dropped: a key of the same name elsewhere (PRFC's
    ``controller.hold``, an unknown top-level ``ramp``) stays in the location.
    """
    return _walk(model, loc)[0]


def _walk(model: type[BaseModel] | None, loc: tuple) -> tuple[tuple, Any]:
    """(``loc`` without union tags, the model its last element is a key of, or None)."""
    out: list = []
    node: Any = model
    parent: Any = model
    members: dict[str, type[BaseModel]] = {}
    for p in loc:
        if isinstance(p, int):
            out.append(p)
            continue
        if members and p in members:
            node, members = members[p], {}
            continue
        out.append(p)
        parent = node
        members = {}
        field = (
            node.model_fields.get(p)
            if isinstance(node, type) and issubclass(node, BaseModel)
            else None
        )
        if field is None:
            node = None
            continue
        members = _union_members(field.annotation)
        node = None if members else _unwrap(field.annotation)
    return tuple(out), parent


def _unwrap(tp: Any) -> type[BaseModel] | None:
    """The pydantic model inside ``X | None``, ``list[X]``, ``dict[str, X]``, ``Annotated``."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return tp
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is typing.Annotated:
        return _unwrap(args[0])
    if origin in (list, tuple):
        return _unwrap(args[0]) if args else None
    if origin is dict:
        return _unwrap(args[1]) if len(args) == 2 else None
    if origin in (typing.Union, types.UnionType):
        found = [m for m in (_unwrap(a) for a in args) if m is not None]
        return found[0] if len(found) == 1 else None
    return None


def check_presets(recipe: Any, where: str) -> None:
    """Every ``rig.wires[i].preset`` is a plant preset or an existing ``file:PATH``."""
    from smarig.plant import PRESETS

    for i, w in enumerate(recipe.rig.wires):
        p = w.preset
        if p is None:
            continue
        if p.startswith("file:"):
            if not Path(p[len("file:") :]).is_file():
                raise RecipeError(
                    f"{where}: rig.wires[{i}].preset: no such preset file "
                    f"{p[len('file:') :]!r} (write one with smarig fit)"
                )
            from smarig.errors import PlantError
            from smarig.plant.params import load_preset_file

            try:  # its content too: the heat budget and sim:// read it
                load_preset_file(p[len("file:") :])
            except PlantError as exc:
                raise RecipeError(f"{where}: rig.wires[{i}].preset: {exc}") from None
            continue
        if p not in PRESETS:
            close = difflib.get_close_matches(p, list(PRESETS), n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise RecipeError(
                f"{where}: rig.wires[{i}].preset: unknown preset {p!r}{hint}; "
                f"known: {', '.join(PRESETS)}, or file:PATH (smarig fit)"
            )


def heating_start_s(mode: str, controller: Any) -> float | None:
    """Device time at which the mode first heats, when the recipe fixes it."""
    if mode == "binary":
        return float(controller.heat_start_s)
    if mode == "profile":
        return float(controller.start_s)
    if mode == "prfc":
        return float(controller.start_s)
    return None


def check_binary_heating(mode: str, controller: Any, recipe: Any, where: str) -> None:
    """A full-power binary pulse shorter than the full-power interlock."""
    if mode != "binary":
        return
    lim = recipe.interlocks.max_full_power_s
    full = SUPPLY_V * recipe.interlocks.full_power_duty / PWM_MAX
    if controller.volts < full:
        return
    for key, s in [
        ("heat_s", controller.heat_s),
        *((f"heat_s_per_wire.{n}", v) for n, v in controller.heat_s_per_wire.items()),
    ]:
        if s >= lim:
            raise RecipeError(
                f"{where}: controller.{key}: {s:g} s at {controller.volts:g} V reaches the "
                f"interlock interlocks.max_full_power_s ({lim:g} s), which would end the run as "
                f"failed at {s:g} s; heat for less than {lim:g} s, or raise the limit "
                "deliberately if the wire can take it"
            )


def recipe_warnings(loaded: Any) -> list[str]:
    """What would run but probably not as meant: the controller's own warnings, and a run
    that ends before its heating starts (a short run that only checks the port and
    sensors is legitimate, so it is a warning, not an error)."""
    out = list(getattr(loaded.controller, "warnings", lambda: [])())
    start = heating_start_s(loaded.mode, loaded.controller)
    d = loaded.recipe.duration_s
    if start is not None and d <= start:
        out.append(
            f"duration_s: the run ends at {d:g} s, before its heating starts at "
            f"{start:g} s: nothing will be heated (give a longer --duration to heat)"
        )
    return out


def check_recipe(mode: str, controller: Any, recipe: Any, where: str) -> None:
    check_presets(recipe, where)
    check_binary_heating(mode, controller, recipe, where)


def duration_override(duration_s: float | None) -> list[str]:
    """``--duration S`` as the ``--set duration_s=S`` it stands for (so run.yaml keeps the
    duration that was run); rejects S <= 0."""
    if duration_s is None:
        return []
    if not duration_s > 0:
        raise RecipeError(f"--duration: expected a positive number of seconds, got {duration_s:g}")
    return [f"duration_s={duration_s!r}"]
