"""Fixtures of the operator tests (helpers: cli_session.py)."""

from __future__ import annotations

import pytest
from cli_session import PtyRun


@pytest.fixture
def pty_run():
    runs: list[PtyRun] = []

    def start(args: list[str], **kw) -> PtyRun:
        r = PtyRun(args, **kw)
        runs.append(r)
        return r

    yield start
    for r in runs:
        if r.proc.poll() is None:
            r.proc.kill()
            r.proc.wait()
