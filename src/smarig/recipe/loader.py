"""Load a YAML recipe, apply includes and ``--set`` overrides, validate.

Errors are :class:`smarig.errors.RecipeError` naming the file and the key
path, e.g. ``configs/prfc.yaml: controller.heat_s: expected a number, got
'fast'``.
"""

from __future__ import annotations

import copy
import re
import reprlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from smarig import yamlkeys
from smarig.errors import RecipeError
from smarig.recipe.rigfile import apply_commissioned
from smarig.recipe.schema import Recipe, controller_schema, known_modes
from smarig.yamlkeys import UniqueKeyLoader


@dataclass(frozen=True)
class LoadedRecipe:
    """A validated recipe.

    Attributes
    ----------
    path : Path or None
    mode : str
    recipe : Recipe
    controller : pydantic model of the mode's controller section
    data : dict
        The merged recipe as run (includes and overrides applied), for run.yaml.
    """

    path: Path | None
    mode: str
    recipe: Recipe
    controller: BaseModel
    data: dict[str, Any]


def _where(path: Path | str | None) -> str:
    return str(path) if path is not None else "<recipe>"


#: Largest recipe file (or ``--set`` value) accepted, bytes: recipes are a few kB.
MAX_RECIPE_BYTES = 1 << 20
#: Most YAML nodes a recipe may expand to once aliases are followed (a "billion
#: laughs" file expands to 10^9 from a few hundred bytes).
MAX_YAML_NODES = 100_000

_short_repr = reprlib.Repr()
_short_repr.maxstring = 80
_short_repr.maxother = 80
_short_repr.maxlist = _short_repr.maxtuple = _short_repr.maxdict = 6
_short_repr.maxlevel = 2


def short_repr(value: Any) -> str:
    """A bounded repr for error messages (never the whole of a large input)."""
    return _short_repr.repr(value)


def _expanded_size(root: yaml.Node, limit: int) -> int:
    """Nodes of the document with every alias expanded, counted up to just past ``limit``
    (each distinct node is sized once: linear time in the file, whatever it expands to;
    a recursive alias counts as unbounded)."""
    sizes: dict[int, int] = {}
    busy: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if key in sizes:
            continue
        if isinstance(node, yaml.ScalarNode):
            sizes[key] = 1
            continue
        kids = list(node.value) if isinstance(node, yaml.SequenceNode) else [
            x for kv in node.value for x in kv]
        if done:
            busy.discard(key)
            sizes[key] = min(limit + 1, 1 + sum(sizes[id(k)] for k in kids))
            continue
        if key in busy:
            return limit + 1  # recursive: the node contains itself
        busy.add(key)
        stack.append((node, True))
        for k in kids:
            if id(k) in busy:
                return limit + 1
            if id(k) not in sizes:
                stack.append((k, False))
    return sizes[id(root)]


def safe_load_bounded(text: str, where: str) -> Any:
    """``yaml.safe_load`` with the size and the alias expansion bounded before anything
    is built (:data:`MAX_RECIPE_BYTES`, :data:`MAX_YAML_NODES`), and a key given twice
    in one mapping refused (:mod:`smarig.yamlkeys`)."""
    if len(text) > MAX_RECIPE_BYTES:
        raise RecipeError(f"{where}: {len(text)} bytes, more than a recipe may have "
                          f"({MAX_RECIPE_BYTES} bytes)")
    loader = UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        n = _expanded_size(node, MAX_YAML_NODES)
        if n > MAX_YAML_NODES:
            raise RecipeError(f"{where}: the YAML expands to more than {MAX_YAML_NODES} values "
                              "(aliases (*name) repeated inside each other?): not a recipe")
        return loader.construct_document(node)
    finally:
        loader.dispose()


def read_yaml(path: Path) -> Any:
    """Parse a YAML file, turning every failure into a RecipeError naming the file."""
    try:
        size = path.stat().st_size
        if size > MAX_RECIPE_BYTES:
            raise RecipeError(f"{path}: {size} bytes, more than a recipe may have "
                              f"({MAX_RECIPE_BYTES} bytes)")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise RecipeError(f"{path}: no such recipe file") from None
    except UnicodeDecodeError as exc:
        raise RecipeError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise RecipeError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        return safe_load_bounded(text, str(path))
    except yaml.YAMLError as exc:
        what = "YAML syntax error: " if isinstance(exc, yaml.MarkedYAMLError) else "YAML error: "
        raise RecipeError(yamlkeys.describe(exc, str(path), what)) from None


def deep_merge(base: dict, top: dict) -> dict:
    """Merge ``top`` into a copy of ``base``; mappings merge, other values replace."""
    out = copy.deepcopy(base)
    for k, v in top.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _load_with_includes(path: Path, seen: tuple[Path, ...] = ()) -> dict:
    data = read_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise RecipeError(f"{path}: expected a mapping of keys at the top, got {type(data).__name__}")
    includes = data.pop("include", [])
    if isinstance(includes, str):
        includes = [includes]
    if not isinstance(includes, list) or not all(isinstance(i, str) for i in includes):
        raise RecipeError(f"{path}: include: expected a file name or a list of file names")
    merged: dict = {}
    for inc in includes:
        inc_path = (path.parent / inc).resolve()
        if inc_path in seen:
            raise RecipeError(f"{path}: include: {inc} includes itself")
        try:
            part = _load_with_includes(inc_path, (*seen, path.resolve()))
        except RecipeError as exc:
            raise RecipeError(f"{path}: include {inc}: {exc}") from None
        merged = deep_merge(merged, part)
    return deep_merge(merged, data)


_INDEX = re.compile(r"^([^\[\]]+)((?:\[\d+\])*)$")


def _split_key(key: str) -> list[str | int]:
    parts: list[str | int] = []
    for piece in key.split("."):
        m = _INDEX.match(piece)
        if not m:
            raise RecipeError(f"--set {key}: malformed key (expected dotted.key or list[0].key)")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return [int(p) if isinstance(p, str) and p.isdigit() else p for p in parts]


def apply_override(data: dict, assignment: str) -> tuple[str, Any]:
    """Apply one ``KEY=VALUE`` (value parsed as YAML) in place; returns (key, value)."""
    if "=" not in assignment:
        raise RecipeError(f"--set {assignment}: expected KEY=VALUE (e.g. controller.heat_s=4)")
    key, raw = assignment.split("=", 1)
    key = key.strip()
    try:
        value = safe_load_bounded(raw, f"--set {key}") if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    parts = _split_key(key)
    node: Any = data
    where = ""  # the dotted path walked so far, for the messages

    def _bad_index(i: int) -> RecipeError:
        if not isinstance(node, list):
            return RecipeError(f"--set {key}: {where or '(top)'} is {short_repr(node)}, not a list")
        n = len(node)
        return RecipeError(
            f"--set {key}: index [{i}] out of range ({where} has {n} entr{'y' if n == 1 else 'ies'})"
        )

    def _not_a_mapping(child: str) -> RecipeError:
        return RecipeError(
            f"--set {key}: {where or '(top)'} is {short_repr(node)}, not a mapping: "
            f"it has no key {child!r}"
        )

    for i, p in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(p, int):
            if not isinstance(node, list) or p >= len(node):
                raise _bad_index(p)
            node = node[p]
            where += f"[{p}]"
            continue
        if not isinstance(node, dict):
            raise _not_a_mapping(p)
        if p not in node or node[p] is None:
            node[p] = [] if isinstance(nxt, int) else {}
        node = node[p]
        where += ("." if where else "") + p
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise _bad_index(last)
        node[last] = value
    else:
        if not isinstance(node, dict):
            raise _not_a_mapping(last)
        node[last] = value
    return key, value


def _loc(loc: tuple, prefix: str = "") -> str:
    out = prefix
    for p in loc:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out or "(top)"


def format_validation_error(
    where: str,
    exc: ValidationError,
    prefix: str = "",
    overridden: set[str] | None = None,
    model: type[BaseModel] | None = None,
) -> str:
    from smarig.recipe.checks import strip_union_tags, suggest_key

    lines = []
    for err in exc.errors():
        raw = tuple(err["loc"])
        loc = strip_union_tags(model, raw)
        path = _loc(loc, prefix)
        msg = err["msg"]
        kind = err["type"]
        if kind == "extra_forbidden":
            msg = "unknown key" + suggest_key(model, raw)
        elif kind == "missing":
            msg = "required key is missing"
        got = ""
        if kind not in ("missing",) and "input" in err and not isinstance(err["input"], dict):
            got = f", got {short_repr(err['input'])}"
        from_set = overridden is not None and any(
            o == path or o.startswith((path + ".", path + "[")) for o in overridden
        )
        key = f"{path} (from --set)" if from_set else path
        lines.append(f"{where}: {key}: {msg[0].lower() + msg[1:]}{got}")
    return "\n".join(lines)


def load_recipe(
    path: str | Path | None,
    mode: str | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    data: dict | None = None,
) -> LoadedRecipe:
    """Load and validate a recipe file (or an already-parsed mapping ``data``)."""
    p = Path(path) if path is not None else None
    where = _where(p)
    if data is None:
        if p is None:
            raise RecipeError("no recipe given")
        data = _load_with_includes(p)
    else:
        data = copy.deepcopy(data)
    overridden: set[str] = set()
    for a in overrides:
        try:
            key, _ = apply_override(data, a)
        except RecipeError as exc:
            raise RecipeError(f"{where}: {exc}") from None
        overridden.add(key)
    file_mode = data.get("mode")
    if file_mode is not None and not isinstance(file_mode, str):
        raise RecipeError(
            f"{where}: mode{' (from --set)' if 'mode' in overridden else ''}: expected a mode "
            f"name such as prfc, got {short_repr(file_mode)}"
        )
    if mode is None:
        mode = file_mode
    if mode is None:
        if "rig" not in data:
            raise RecipeError(
                f"{where}: no mode given and no rig: this looks like a fragment that recipes "
                "include (include: FILE), not a recipe; validate a recipe that includes it"
            )
        raise RecipeError(f"{where}: no mode given (add 'mode:' or name it on the command line)")
    if mode not in known_modes():
        src = (
            ("mode (from --set)" if "mode" in overridden else "mode")
            if mode == file_mode
            else "mode (the command's)"
        )
        raise RecipeError(
            f"{where}: {src}: unknown mode {short_repr(mode)} (known: {', '.join(known_modes())})"
        )
    if file_mode is not None and file_mode != mode:
        raise RecipeError(
            f"{where}: mode: this is a {short_repr(file_mode)} recipe, not {short_repr(mode)} "
            f"(run 'smarig run {file_mode} ...' or pick a {mode} recipe)"
        )
    try:
        schema = controller_schema(mode)
    except KeyError as exc:
        raise RecipeError(f"{where}: mode: {exc.args[0]}") from None
    # A rig fragment's per-wire sections fill the mode's keys the recipe leaves unset
    # (smarig.recipe.rigfile); they stay in the recipe as run, for its provenance.
    commissioned = apply_commissioned(data, mode, where)
    try:
        recipe = Recipe.model_validate(data)
    except ValidationError as exc:
        raise RecipeError(
            format_validation_error(where, exc, overridden=overridden, model=Recipe)
        ) from None
    try:
        controller = schema.model_validate(recipe.controller)
    except ValidationError as exc:
        raise RecipeError(
            format_validation_error(
                where, exc, prefix="controller", overridden=overridden, model=schema
            )
        ) from None
    names = recipe.wire_names()
    for field in ("wires",):
        chosen = getattr(controller, field, None)
        if chosen:
            for i, w in enumerate(chosen):
                if w not in names:
                    raise RecipeError(
                        f"{where}: controller.{field}[{i}]: no wire named {w!r} "
                        f"(rig.wires has {', '.join(names)})"
                    )
    check = getattr(controller, "check_against", None)
    if check is not None:
        check(recipe, where)
    from smarig.recipe.checks import check_recipe

    check_recipe(mode, controller, recipe, where)
    data = dict(data)
    data["mode"] = mode
    if commissioned is not None:
        data["commissioned"] = commissioned
    return LoadedRecipe(p, mode, recipe, controller, data)


__all__ = ["LoadedRecipe", "load_recipe", "apply_override", "deep_merge", "known_modes", "read_yaml"]
