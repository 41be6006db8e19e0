"""Static checks the suite enforces: ruff (style, imports, bugbear) and mypy (types,
with pydantic's plugin) over the code that ships (pyproject.toml configures both)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from _shared import ROOT


def _tool(name: str) -> list[str]:
    exe = Path(sys.executable).with_name(name)
    if exe.exists():
        return [str(exe)]
    found = shutil.which(name)
    if found is None:
        pytest.fail(f"{name} is not installed: `pip install -e '.[test]'` (scripts/test.sh does)")
    return [found]


def test_ruff_finds_nothing():
    r = subprocess.run([*_tool("ruff"), "check", "src", "tests", "benchmarks"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_finds_nothing_in_src():
    r = subprocess.run([*_tool("mypy"), "src"], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_cli_starts_without_importing_scipy_matplotlib_or_numba():
    # Every command builds the whole parser; scipy.signal alone took 1-3 s to import on a
    # slow machine (`smarig --help` 2.9 s, now 1.0 s). Heavy imports wait for the command.
    code = ("import sys\nfrom smarig.cli import main\ntry:\n    main(['--help'])\n"
            "except SystemExit:\n    pass\n"
            "print(sorted(m for m in ('scipy', 'matplotlib', 'numba') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=60, env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]", r.stdout


def test_run_help_and_recipe_parsing_do_not_import_numba():
    # numba (and its compile) waits for the first plant: `smarig run --help` and loading a
    # recipe must not pay for it.
    code = ("import sys\nfrom smarig.cli import main\ntry:\n    main(['run', '--help'])\n"
            "except SystemExit:\n    pass\n"
            "from smarig.recipe import load_recipe\nload_recipe('configs/binary.yaml')\n"
            "import smarig.plant\n"
            "print('numba' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=60, env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "False", r.stdout


def test_no_two_test_files_share_a_name():
    # the test folders are not packages: two files of one basename collide at collection
    # ("import file mismatch") when pytest runs both
    from collections import Counter

    names = Counter(p.name for p in (ROOT / "tests").rglob("test_*.py"))
    assert [n for n, c in names.items() if c > 1] == []
