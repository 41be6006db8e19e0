"""Fixtures of the commissioning tests (helpers: helpers.py)."""

import pytest
from helpers import run_commission


@pytest.fixture(scope="session")
def sim_commissioned(tmp_path_factory):
    """One commissioning of the simulated sma1 and sma2 on sim://, shared by the tests."""
    return run_commission(tmp_path_factory.mktemp("commission_sim"))
