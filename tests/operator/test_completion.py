"""Shell completion through argcomplete (docs/cli.md, "Shell completion"): the shell's
request is simulated as bash sends it (environment, answer on file descriptor 8)."""

from __future__ import annotations

import os
import subprocess
import sys

from _shared import ROOT


def _complete(line: str) -> set[str]:
    env = dict(
        os.environ,
        _ARGCOMPLETE="1",
        COMP_LINE=line,
        COMP_POINT=str(len(line)),
        _ARGCOMPLETE_IFS="\v",
        _ARGCOMPLETE_SUPPRESS_SPACE="1",
    )
    env.pop("_ARGCOMPLETE_SHELL", None)
    cmd = f"{sys.executable} -m smarig 8>&1 9>/dev/null"
    p = subprocess.run(
        ["bash", "-c", cmd], env=env, cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    return {w.strip() for w in p.stdout.split("\v") if w.strip()}


def test_subcommands_modes_and_options_complete():
    assert {"run", "runs", "recipes", "report"} <= _complete("smarig r")
    assert _complete("smarig run p") == {"profile", "prfc", "prdfc"}
    assert "--duration" in _complete("smarig run binary --d")
    assert "--since" in _complete("smarig runs --s")


def test_the_entry_point_is_marked_for_global_completion():
    import smarig.cli

    with open(smarig.cli.__file__, encoding="utf-8") as f:
        assert "PYTHON_ARGCOMPLETE_OK" in f.read(1024)
