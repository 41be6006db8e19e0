"""Every key of every shipped recipe, set to a value of the wrong shape or with an unknown
key under it, gets a clear ``error: <recipe>: ...`` from ``smarig validate`` (exit 2), never
a traceback: what an engineer editing a recipe or typing ``--set`` sees.

Found this way (and fixed): an unknown key named like a union tag (``hold``, ``ramp``)
crashed the error formatter, ``mode: [1, 2]`` crashed the mode lookup and a scalar
``rig.wires`` crashed the rig fragment's merge.
"""

from __future__ import annotations

import contextlib
import io

import pytest
import yaml

from _shared import ROOT
from smarig.cli import main

RECIPES = sorted(p.name for p in (ROOT / "configs").glob("*.yaml"))
BAD = ("x", "[1, 2]", "{a: 1}", "null")


def _run(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(["validate", *args])
        except SystemExit as exc:  # argparse
            rc = int(exc.code or 0)
    return rc, out.getvalue(), err.getvalue()


def _leaves(d, pre=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, f"{pre}.{k}" if pre else str(k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _leaves(v, f"{pre}[{i}]")
    if pre:
        yield pre


@pytest.mark.slow
@pytest.mark.parametrize("name", RECIPES)
def test_every_key_with_a_bad_value_or_an_unknown_child_is_a_clear_error(name):
    path = str(ROOT / "configs" / name)
    rc, out, err = _run(path, "--print")
    assert rc == 0, err
    keys = sorted(set(_leaves(yaml.safe_load(out))))
    assert len(keys) > 10
    tries = [(k, v) for k in keys for v in BAD] + [(k + ".zz", "1") for k in keys]
    tries += [("zz", "1"), ("hold.x", "1"), ("controller.ramp", "1")]
    unclear = []
    for key, value in tries:
        rc, out, err = _run(path, "--set", f"{key}={value}")
        text = out + err
        if "Traceback" in text or rc not in (0, 2) or (rc == 2 and f"error: {path}: " not in text):
            unclear.append((key, value, rc, text.strip().splitlines()[-1:] if text else ""))
    assert not unclear, unclear[:5]
