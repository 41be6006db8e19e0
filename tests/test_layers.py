"""The layering rules of docs/architecture.md, checked over the import graph by import-linter.

The contracts are in pyproject.toml (``[tool.importlinter]``): ``plant`` and
``control`` import no serial link, runner, record or cli; the simulated board
(``sim``: URL handlers, emulated firmware, simavr machinery) never imports the runner or the cli; nothing
imports ``cli``. Forbidden imports count directly and through any chain of
other modules.

The rules are shown to bite: a copy of the package with one deliberately wrong
module added breaks exactly the contract it violates.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from _shared import ROOT, SRC

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

LINT = Path(sys.executable).with_name("lint-imports")

pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed")


def _lint(pythonpath: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(pythonpath), COLUMNS="200")
    return subprocess.run([str(LINT), "--no-cache", "--no-logo"], cwd=cwd, env=env,
                          capture_output=True, text=True, check=False, timeout=120)  # fmt: skip


def _contracts() -> list[dict]:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return cfg["tool"]["importlinter"]["contracts"]


def test_the_package_keeps_its_layers():
    r = _lint(SRC, ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "3 kept, 0 broken" in r.stdout


def test_nothing_imports_cli_covers_every_package():
    """A new top-level module is under the rule without anyone listing it by hand."""
    (rule,) = [c for c in _contracts() if c["name"] == "nothing imports cli"]
    top = {p.stem if p.is_file() else p.name for p in (SRC / "smarig").iterdir()
           if (p.suffix == ".py" or (p / "__init__.py").exists()) and not p.name.startswith("_")}  # fmt: skip
    assert set(rule["source_modules"]) == {f"smarig.{m}" for m in top - {"cli"}}


WRONG = {
    # module added to a copy of the package -> the contract it must break
    "plant/_wrong.py": ("from smarig.runner import Runner\n", "plant and control are pure"),
    "control/_wrong.py": ("import serial\n", "plant and control are pure"),
    "sim/_wrong.py": ("from smarig.runner.loop import Runner\n", "the simulated board"),
    "record/_wrong.py": ("from smarig.cli import main\n", "nothing imports cli"),
}


@pytest.mark.parametrize("where", sorted(WRONG))
def test_a_wrong_import_breaks_its_contract(tmp_path, where):
    code, contract = WRONG[where]
    shutil.copytree(SRC / "smarig", tmp_path / "src" / "smarig",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    (tmp_path / "src" / "smarig" / where).write_text(code, encoding="utf-8")
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    r = _lint(tmp_path / "src", tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    broken = [ln for ln in r.stdout.splitlines() if ln.endswith("BROKEN")]
    assert len(broken) == 1 and broken[0].startswith(contract), r.stdout
    assert f"smarig.{where[:-3].replace('/', '.')}" in r.stdout  # the report names the module
