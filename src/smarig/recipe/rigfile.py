"""Rig fragments: the per-wire constants a lab measures on its own wires.

A *rig fragment* is a YAML file a recipe includes (``include: rigs/my-rig.yaml``)
with one section per wire under the top-level key ``commissioned``::

    commissioned:
      sma1:
        heat_s: 5.0              # heating time at full voltage, s
        phase_resistances: {r_mf_ohm: ..., r_as_ohm: ..., r_af_ohm: ..., r_ms_ohm: ..., stroke_mm: ...}
        hold_duty: 23.1          # balance duty that holds the wire at R_ms, PWM counts
        provenance: {date: ..., firmware: ..., smarig_version: ..., runs: [...]}

``smarig commission`` writes it; ``smarig identify --write`` updates the
``phase_resistances`` of the wires it identified and keeps everything else.

When a recipe is loaded (:func:`apply_commissioned`), each section of a wire
the recipe's rig names fills the keys of the recipe's mode that the recipe
does not set itself (a recipe's own value, or ``--set``, always wins, down to one
phase resistance of one wire):

========== ==============================================================
mode       keys filled per wire
========== ==============================================================
prfc       ``controller.phase_resistances``, ``controller.heating.heat_s_per_wire``
           (``heat_s``), ``controller.hold.first_duty_per_wire`` (``hold_duty``)
prdfc      ``controller.phase_resistances``, ``controller.hold_start_duty`` (``hold_duty``)
displacement ``controller.phase_resistances``
========== ==============================================================

A per-wire mapping the recipe (or ``--set``) gives empty, e.g.
``--set controller.heating.heat_s_per_wire={}``, stays empty: no wire gets the
fragment's value for that key. Sections of wires the rig does not name are ignored (one fragment serves a
recipe that uses only some of the rig's wires).

Older fragments of the shape ``controller: {phase_resistances: {...}}`` (what
``identify --write`` wrote before) are still plain recipe fragments and load
as before; :func:`merge_phase_resistances` updates either shape.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from smarig import yamlkeys
from smarig.errors import RecipeError

KEY = "commissioned"
PHASE_KEYS = ("r_mf_ohm", "r_as_ohm", "r_af_ohm", "r_ms_ohm", "stroke_mm")

#: mode -> (section key, dotted controller path) pairs filled per wire.
_FILLS: dict[str, tuple[tuple[str, tuple[str, ...]], ...]] = {
    "prfc": (
        ("phase_resistances", ("phase_resistances",)),
        ("heat_s", ("heating", "heat_s_per_wire")),
        ("hold_duty", ("hold", "first_duty_per_wire")),
    ),
    "prdfc": (
        ("phase_resistances", ("phase_resistances",)),
        ("hold_duty", ("hold_start_duty",)),
    ),
    "displacement": (("phase_resistances", ("phase_resistances",)),),
}


def apply_commissioned(data: dict[str, Any], mode: str, where: str) -> dict[str, Any] | None:
    """Pop ``commissioned`` from a merged recipe mapping and fill the mode's per-wire keys.

    Returns the popped sections (None without any), so the caller can keep them in the
    recipe as run (run.yaml). Raises RecipeError naming the key on a malformed section.
    """
    sections = data.pop(KEY, None)
    if sections is None:
        return None
    if not isinstance(sections, dict):
        raise RecipeError(f"{where}: {KEY}: expected a mapping of wire sections")
    wires = data.get("rig", {}).get("wires", []) if isinstance(data.get("rig"), dict) else []
    if not isinstance(wires, list):
        wires = []  # the schema names the bad rig.wires
    names = [w.get("name") for w in wires if isinstance(w, dict)]
    ctrl = data.setdefault("controller", {})
    if not isinstance(ctrl, dict):
        return sections
    # a per-wire mapping the recipe (or --set) gives as {} means "none for any wire"
    empty: set[tuple[str, ...]] = set()
    for _key, path in _FILLS.get(mode, ()):
        node: Any = ctrl
        for part in path:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and not node:
            empty.add(path)
    for wire, sec in sections.items():
        if not isinstance(sec, dict):
            raise RecipeError(f"{where}: {KEY}.{wire}: expected a mapping (heat_s, "
                              "phase_resistances, hold_duty, provenance)")
        if wire not in names:
            continue
        for key, path in _FILLS.get(mode, ()):
            if key not in sec or sec[key] is None or path in empty:
                continue
            node = ctrl
            for p in path:
                if node.get(p) is None:
                    node[p] = {}
                node = node[p]
                if not isinstance(node, dict):
                    raise RecipeError(f"{where}: controller.{'.'.join(path)}: expected a mapping")
            mine = node.get(wire)
            if isinstance(mine, dict) and isinstance(sec[key], dict):
                # the recipe (or --set) gives some of the wire's values: the fragment the rest
                for k, v in sec[key].items():
                    mine.setdefault(k, copy.deepcopy(v))
            else:
                node.setdefault(wire, copy.deepcopy(sec[key]))
    return sections


# ----------------------------------------------------------------- reading and merging


def read_fragment(path: Path) -> dict[str, Any]:
    """The fragment at ``path`` as a mapping ({} when the file does not exist)."""
    if not path.exists():
        return {}
    try:
        doc = yamlkeys.load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise RecipeError(yamlkeys.describe(exc, str(path), "YAML error: ")) from None
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise RecipeError(f"{path}: expected a mapping at the top, got {type(doc).__name__}")
    return doc


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _diff(prefix: str, old: Any, new: Any, out: list[str]) -> None:
    if prefix.endswith(".provenance") or prefix == "provenance":
        if old != new:
            date = new.get("date", "") if isinstance(new, Mapping) else ""
            out.append(f"~ {prefix}: {'new runs' if old else 'recorded'}" + (f" ({date})" if date else ""))
        return
    if isinstance(old, Mapping) or isinstance(new, Mapping):
        old = old if isinstance(old, Mapping) else {}
        new = new if isinstance(new, Mapping) else {}
        for k in list(old) + [k for k in new if k not in old]:
            _diff(f"{prefix}.{k}" if prefix else str(k), old.get(k), new.get(k), out)
        return
    if old == new:
        return
    if isinstance(old, float) and isinstance(new, float) and math.isclose(old, new, rel_tol=1e-12):
        return
    if old is None:
        out.append(f"+ {prefix}: {_fmt(new)}")
    elif new is None:
        out.append(f"- {prefix}: {_fmt(old)}")
    elif isinstance(old, (int, float)) and isinstance(new, (int, float)) and not isinstance(
        old, bool
    ):
        rel = f" ({100 * (new - old) / old:+.1f} %)" if old else ""
        out.append(f"~ {prefix}: {_fmt(old)} -> {_fmt(new)}{rel}")
    else:
        out.append(f"~ {prefix}: {_fmt(old)} -> {_fmt(new)}")


def diff_lines(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """What changed from ``old`` to ``new``, one line per leaf: ``+`` new, ``-`` gone,
    ``~`` changed (with the relative change of a number); a changed ``provenance`` is one
    line."""
    out: list[str] = []
    _diff("", dict(old), dict(new), out)
    return out


def merge_wire_sections(doc: dict[str, Any], sections: Mapping[str, Mapping[str, Any]]
                        ) -> tuple[dict[str, Any], list[str]]:
    """``doc`` with each wire of ``sections`` replaced in ``commissioned`` (others kept);
    returns the new document and the lines of what changed."""
    new = copy.deepcopy(doc)
    comm = new.setdefault(KEY, {})
    if not isinstance(comm, dict):
        raise RecipeError(f"{KEY}: expected a mapping of wire sections")
    for wire, sec in sections.items():
        comm[wire] = copy.deepcopy(dict(sec))
    return new, diff_lines(doc.get(KEY) or {}, comm)


def merge_phase_resistances(doc: dict[str, Any], values: Mapping[str, Mapping[str, float]]
                            ) -> tuple[dict[str, Any], list[str]]:
    """``doc`` with the phase resistances of the wires in ``values`` replaced, the other
    wires and keys kept. A rig fragment (``commissioned``) has them in each wire's
    section; any other document in ``controller.phase_resistances``."""
    new = copy.deepcopy(doc)
    if KEY in new:
        comm = new[KEY]
        if not isinstance(comm, dict):
            raise RecipeError(f"{KEY}: expected a mapping of wire sections")
        for wire, ph in values.items():
            sec = comm.setdefault(wire, {})
            sec["phase_resistances"] = dict(ph)
        return new, diff_lines(doc.get(KEY) or {}, comm)
    ctrl = new.setdefault("controller", {})
    if not isinstance(ctrl, dict):
        raise RecipeError("controller: expected a mapping")
    table = ctrl.setdefault("phase_resistances", {})
    if not isinstance(table, dict):
        raise RecipeError("controller.phase_resistances: expected a mapping of wires")
    for wire, ph in values.items():
        table[wire] = dict(ph)
    old = (doc.get("controller") or {}).get("phase_resistances") or {}
    return new, diff_lines(old, table)


def leading_comments(path: Path) -> str:
    """The comment block an existing file starts with (without the ``#``), '' if none: a
    merge keeps the explanation a lab wrote at the top of its file."""
    if not path.exists():
        return ""
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        out.append(line[2:] if line.startswith("# ") else line[1:])
    return "\n".join(out) + ("\n" if out else "")


def dump_fragment(doc: Mapping[str, Any], header: str) -> str:
    """YAML text of a fragment, ``header`` as leading comment lines (keys in the order
    given, block style, floats as written)."""
    lines = [f"# {h}" if h else "#" for h in header.rstrip("\n").splitlines()]
    body = yaml.safe_dump(dict(doc), sort_keys=False, default_flow_style=False, width=100)
    return "\n".join(lines) + ("\n" if lines else "") + body


def write_fragment(path: Path, doc: Mapping[str, Any], header: str) -> None:
    """Write atomically (a crash leaves the old file or the new one, never half)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(dump_fragment(doc, header), encoding="utf-8")
    tmp.replace(path)


def phase_dict(r_mf: float, r_as: float, r_af: float, r_ms: float, stroke_mm: float
               ) -> dict[str, float]:
    """The ``phase_resistances`` entry of one wire, rounded as identify prints it."""
    return {"r_mf_ohm": round(r_mf, 5), "r_as_ohm": round(r_as, 5), "r_af_ohm": round(r_af, 5),
            "r_ms_ohm": round(r_ms, 5), "stroke_mm": round(stroke_mm, 4)}
