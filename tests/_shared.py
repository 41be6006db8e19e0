"""The tests' shared helpers: the repository's paths and a smarig subprocess's environment.

Importable from every test module as ``_shared`` (``pythonpath = ["tests"]`` in
pyproject.toml's pytest settings), like the per-folder helper modules
(``harness``, ``fitcases``, ...) are from their own folder's tests. Helpers live
in named modules, not in ``conftest.py``: every folder's conftest is a module
called ``conftest``, so ``from conftest import ...`` gets whichever was imported
first when two folders run in one pytest call.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
CONFIGS = ROOT / "configs"
DATA = ROOT / "tests" / "data"
BINARY = str(CONFIGS / "binary.yaml")
#: A profile recipe that trips interlocks.max_full_power_s on purpose.
INTERLOCK = str(DATA / "interlock_profile.yaml")


def src_env(**extra: str) -> dict[str, str]:
    """This process's environment with the repository's ``src`` first on PYTHONPATH (a
    subprocess then runs this checkout's smarig, not an installed copy), plus ``extra``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")]).strip(os.pathsep)
    env.update(extra)
    return env


def smarig_argv(*args: str) -> list[str]:
    """``python -m smarig ARGS`` with this interpreter."""
    return [sys.executable, "-m", "smarig", *args]
