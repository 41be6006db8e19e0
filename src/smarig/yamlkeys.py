"""YAML for files people edit: a key given twice in one mapping is an error, not a choice.

PyYAML keeps the last of two equal keys without a word, so a recipe edited by hand
with ``heat_s: 5`` left above a new ``heat_s: 7`` would run with 7 and validate
"ok". :class:`UniqueKeyLoader` (a ``yaml.SafeLoader``) refuses it with the line of
each; a merge key (``<<: *base``) and the keys that override what it brings in are
not duplicates. The recipe loader, rig fragments, preset files and the sweep's YAML
values read through it.
"""

from __future__ import annotations

from typing import Any

import yaml
from yaml.constructor import ConstructorError

_MERGE = "tag:yaml.org,2002:merge"


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping."""

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            first: dict[tuple[str, str], yaml.Node] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE or not isinstance(key_node, yaml.ScalarNode):
                    continue
                k = (key_node.tag, key_node.value)
                if k in first:
                    raise ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"key {key_node.value!r} given twice in one mapping (first at line "
                        f"{first[k].start_mark.line + 1}); YAML would keep only the last",
                        key_node.start_mark)
                first[k] = key_node
        return super().construct_mapping(node, deep=deep)  # type: ignore[arg-type]


def load(text: str) -> Any:
    """``yaml.safe_load`` of ``text`` with :class:`UniqueKeyLoader`."""
    return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass


def describe(exc: yaml.YAMLError, where: str, what: str = "") -> str:
    """``where:LINE:COL: what problem`` for a YAML error with a position (one line, not
    PyYAML's quoted excerpt), else ``where: what error``."""
    if isinstance(exc, yaml.MarkedYAMLError):
        m = exc.problem_mark
        at = f":{m.line + 1}:{m.column + 1}" if m is not None else ""
        return f"{where}{at}: {what}{exc.problem}"
    return f"{where}: {what}{exc}"
