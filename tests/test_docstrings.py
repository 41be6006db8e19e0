"""Docstrings that document parameters document the signature, and the docstring examples run.

As python-control checks its own: for every function or class in src/smarig whose
docstring has a numpydoc ``Parameters`` section, the names listed there are exactly the
signature's (``self``/``cls``, ``*args`` and ``**kwargs`` aside; a class is checked
against its ``__init__``). The examples (``>>>``) in the docstrings run as doctests.
"""

from __future__ import annotations

import ast
import doctest
import importlib
import re

import pytest

from _shared import SRC

PKG = SRC / "smarig"
_SECTION = re.compile(r"^Parameters\n-{5,}\n", re.M)
_NEXT = re.compile(r"\n\n?[A-Z][A-Za-z ]+\n-{5,}")
_NAME = re.compile(r"^([A-Za-z_]\w*(?:\s*,\s*[A-Za-z_]\w*)*)\s*(?::|$)")


def documented(doc: str) -> list[str] | None:
    """The parameter names a numpydoc docstring lists (None: no Parameters section)."""
    parts = _SECTION.split(doc, maxsplit=1)
    if len(parts) < 2:
        return None
    out: list[str] = []
    for line in _NEXT.split(parts[1], maxsplit=1)[0].splitlines():
        m = _NAME.match(line)
        if m:
            out += [x.strip() for x in m.group(1).split(",")]
    return out


def signature_names(args: ast.arguments) -> list[str]:
    return [a.arg for a in args.posonlyargs + args.args + args.kwonlyargs
            if a.arg not in ("self", "cls")]


def mismatches(source: str, where: str) -> list[str]:
    bad = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            continue
        doc = ast.get_docstring(node)
        names = documented(doc) if doc else None
        if names is None:
            continue
        if isinstance(node, ast.ClassDef):
            init = next((b for b in node.body
                         if isinstance(b, ast.FunctionDef) and b.name == "__init__"), None)
            if init is None:
                continue  # a dataclass: its fields are its signature, documented as attributes
            args = init.args
        else:
            args = node.args
        sig = signature_names(args)
        missing = [x for x in sig if x not in names]
        extra = [x for x in names if x not in sig]
        if missing or extra:
            bad.append(f"{where}:{node.lineno} {node.name}: undocumented {missing}, "
                       f"not in the signature {extra}")
    return bad


def test_documented_parameters_match_the_signatures():
    bad = []
    n = 0
    for path in sorted(PKG.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        n += text.count("Parameters\n")
        bad += mismatches(text, str(path.relative_to(SRC)))
    assert n > 20  # the check sees the package
    assert bad == []


def test_the_check_catches_a_missing_and_a_stale_parameter():
    src = '''
def f(a, b, *, c=1):
    """F.

    Parameters
    ----------
    a : int
    d : str
        Gone from the signature.
    """
'''
    (msg,) = mismatches(src, "x.py")
    assert "undocumented ['b', 'c']" in msg and "not in the signature ['d']" in msg


def _modules_with_examples() -> list[str]:
    mods = []
    for path in sorted(PKG.rglob("*.py")):
        if ">>> " in path.read_text(encoding="utf-8"):
            rel = path.relative_to(SRC).with_suffix("")
            mods.append(".".join(p for p in rel.parts if p != "__init__"))
    return mods


@pytest.mark.parametrize("name", _modules_with_examples())
def test_docstring_examples_run(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0, res
