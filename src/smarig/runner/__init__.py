"""The run loop with interlocks and a guaranteed safe stop."""

from smarig.runner.loop import (
    Observer,
    Runner,
    RunResult,
    Snapshot,
    Status,
    StopFlag,
    complete_sim_url,
)
from smarig.runner.modes import build_controller, known_run_modes, register_mode

__all__ = [
    "Observer",
    "RunResult",
    "Runner",
    "Snapshot",
    "Status",
    "StopFlag",
    "build_controller",
    "complete_sim_url",
    "known_run_modes",
    "register_mode",
]
