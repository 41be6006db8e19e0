import contextlib
import io
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


def run_commission(tmp: Path, port: str = "sim://", *args: str) -> dict:
    """``smarig commission`` through the CLI entry point; its output captured."""
    from smarig.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["commission", "--port", port, "--out", str(tmp / "rig.yaml"),
                   "--work", str(tmp / "work"), *args])
    return {"rc": rc, "out": out.getvalue(), "err": err.getvalue(),
            "fragment": tmp / "rig.yaml", "work": tmp / "work", "tmp": tmp}


@pytest.fixture(scope="session")
def sim_commissioned(tmp_path_factory):
    """One commissioning of the simulated sma1 and sma2 on sim://, shared by the tests."""
    return run_commission(tmp_path_factory.mktemp("commission_sim"))
