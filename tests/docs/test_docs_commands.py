"""The README's everyday section and every block of docs/*.md marked runnable, run
command by command on a fresh clone of this tree, so the docs cannot drift.

Marking convention (docs/cli.md, "Runnable examples"): an HTML comment line
``<!-- runnable -->`` directly above a code block (fenced or indented) makes the
block runnable; unmarked blocks are never run. Each line of a runnable block is
one shell command (a trailing backslash continues it; lines starting with ``#``
are comments). A command must exit 0 unless it ends with ``# exit N``. The
blocks of one file run in order in the same clone, README first, then the docs
in name order, so a later block may use the runs of an earlier one.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from _shared import ROOT

MARK = re.compile(
    r"^<!--\s*runnable\s*-->\s*$"
)  # at the start of a line: an indented one is an example
EXIT = re.compile(r"#\s*exit\s+(\d+)\s*$")
TIMEOUT_S = 300


@dataclass(frozen=True)
class Command:
    source: str  # file:line
    text: str
    exit_code: int


def runnable_commands(path: Path) -> list[Command]:
    """The commands of the runnable blocks of one Markdown file, in order."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[Command] = []
    i = 0
    while i < len(lines):
        if not MARK.match(lines[i]):
            i += 1
            continue
        i += 1
        while i < len(lines) and not lines[i].strip():
            i += 1
        block: list[tuple[int, str]] = []
        if i < len(lines) and lines[i].lstrip().startswith("```"):
            i += 1
            while i < len(lines) and not lines[i].lstrip().startswith("```"):
                block.append((i + 1, lines[i]))
                i += 1
            i += 1
        else:
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                if lines[i].strip() and not lines[i].startswith("    "):
                    break
                block.append((i + 1, lines[i][4:]))
                i += 1
        if not block:
            raise AssertionError(f"{path.name}:{i}: <!-- runnable --> with no code block after it")
        pending, start = "", 0
        for n, raw in block:
            s = raw.strip()
            if not pending and (not s or s.startswith("#")):
                continue
            if not pending:
                start = n
            if s.endswith("\\"):
                pending += s[:-1] + " "
                continue
            full = pending + s
            pending = ""
            m = EXIT.search(full)
            out.append(Command(f"{path.name}:{start}", full, int(m.group(1)) if m else 0))
    return out


def everyday_commands() -> list[Command]:
    """The runnable commands of the README's "Everyday use" section."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    m = re.search(r"^## Everyday use\n(.*?)(?=^## )", text, re.M | re.S)
    assert m, "README.md has no '## Everyday use' section"
    tmp = ROOT / "README.md"
    head = text[: m.start(1)].count("\n")
    cmds = [
        c
        for c in runnable_commands(tmp)
        if head < int(c.source.split(":")[1]) <= head + m.group(1).count("\n") + 1
    ]
    return cmds


def _fresh_clone(dest: Path) -> Path:
    """A clone of this tree as it is now: git clone, then the working tree's uncommitted
    tracked changes and new files copied over (in CI the tree is a clean clone)."""
    if (ROOT / ".git").exists() and shutil.which("git"):
        subprocess.run(["git", "clone", "-q", str(ROOT), str(dest)], check=True, timeout=120)
        changed = subprocess.run(
            ["git", "ls-files", "-m", "-o", "--exclude-standard"],
            cwd=ROOT,
            check=True,
            capture_output=True,
            text=True,
        ).stdout.split()
        for rel in changed:
            src = ROOT / rel
            if src.is_file():
                (dest / rel).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest / rel)
        deleted = subprocess.run(
            ["git", "ls-files", "-d"], cwd=ROOT, check=True, capture_output=True, text=True
        ).stdout.split()
        for rel in deleted:
            (dest / rel).unlink(missing_ok=True)
    else:
        shutil.copytree(ROOT, dest, ignore=shutil.ignore_patterns(".venv", "runs", "*.pyc"))
    # the README's `source .venv/bin/activate`: this interpreter's environment
    (dest / ".venv").symlink_to(Path(sys.prefix), target_is_directory=True)
    return dest


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    return _fresh_clone(tmp_path_factory.mktemp("fresh") / "smarig")


def _env(clone: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("DISPLAY", None)  # --plot writes a PNG, no window
    env.pop("WAYLAND_DISPLAY", None)
    env["MPLBACKEND"] = "Agg"
    env["PATH"] = (
        f"{clone / '.venv' / 'bin'}{os.pathsep}{Path(sys.executable).parent}"
        f"{os.pathsep}{env.get('PATH', '')}"
    )
    env["PYTHONPATH"] = str(clone / "src")  # the clone's code, not an installed copy
    env["COLUMNS"] = "120"
    return env


def _run_all(cmds: list[Command], clone: Path) -> list[str]:
    failures = []
    env = _env(clone)
    for c in cmds:
        p = subprocess.run(
            ["bash", "-c", c.text],
            cwd=clone,
            env=env,
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
        if p.returncode != c.exit_code:
            failures.append(
                f"{c.source}: `{c.text}` exited {p.returncode}, the docs say {c.exit_code}\n"
                f"--- stdout (tail)\n{p.stdout[-1500:]}\n--- stderr (tail)\n{p.stderr[-1500:]}"
            )
    return failures


DOCS = sorted((ROOT / "docs").glob("*.md"))


def test_marking_parser_reads_fenced_indented_exit_and_continuations(tmp_path):
    md = tmp_path / "x.md"
    md.write_text(
        "text\n\n    not marked\n\n<!-- runnable -->\n\n    smarig a   # comment\n"
        "    # a comment line\n    smarig b \\\n      --c  # exit 4\n\nprose\n\n"
        "<!-- runnable -->\n```console\nsmarig d\n```\n\n```\nnot marked\n```\n"
    )
    cmds = runnable_commands(md)
    assert [(c.text.split("#")[0].strip(), c.exit_code) for c in cmds] == [
        ("smarig a", 0),
        ("smarig b  --c", 4),
        ("smarig d", 0),
    ]
    assert cmds[1].source == "x.md:9"


@pytest.mark.slow
def test_readme_everyday_section_runs_on_a_fresh_clone(clone):
    cmds = everyday_commands()
    # it covers the everyday tools the issue names
    text = " ".join(c.text for c in cmds)
    for tool in (
        "smarig run ",
        "smarig analyze",
        "smarig runs",
        "smarig recipes",
        "smarig report",
        "smarig plot",
        "smarig validate",
    ):
        assert tool in text, tool
    failures = _run_all(cmds, clone)
    assert not failures, "\n\n".join(failures)
    # the end-of-run summary is what the README shows
    readme = (ROOT / "README.md").read_text()
    assert "next: smarig analyze" in readme and "smarig runs" in readme


RUNNABLE_DOCS = [d for d in DOCS if runnable_commands(d)]


def test_the_docs_have_runnable_blocks():
    names = {d.name for d in RUNNABLE_DOCS}
    assert {"analysis.md", "cli.md", "operating.md", "recipes.md"} <= names, names


@pytest.mark.slow
@pytest.mark.parametrize("doc", RUNNABLE_DOCS, ids=lambda p: p.name)
def test_runnable_doc_commands_succeed(clone, doc):
    cmds = runnable_commands(doc)
    failures = _run_all(cmds, clone)
    assert not failures, "\n\n".join(failures)


USER_FACING = [ROOT / "README.md", *DOCS]


@pytest.mark.parametrize("path", USER_FACING, ids=lambda p: p.name)
def test_user_facing_docs_point_nowhere_outside_the_repository(path):
    text = path.read_text(encoding="utf-8")
    assert "../shared" not in text and "digest" not in text  # the thesis is cited by title
    # relative links resolve inside the repository
    for target in re.findall(r"\]\((?!https?:|#|mailto:)([^)#\s]+)", text):
        resolved = (path.parent / target).resolve()
        assert resolved.is_relative_to(ROOT), f"{path.name}: link {target} leaves the repository"
        assert resolved.exists(), f"{path.name}: link {target} does not exist"


def test_commands_are_shell_parsable():
    for doc in [ROOT / "README.md", *DOCS]:
        for c in runnable_commands(doc):
            shlex.split(c.text, comments=True)
