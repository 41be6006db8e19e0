"""Sweeps and robustness maps: many simulated runs of one recipe over a grid or a Monte Carlo.

``smarig sweep`` (docs/sweeps.md): :mod:`~smarig.sweep.spec` expands the keys,
:mod:`~smarig.sweep.point` runs and judges one point (the seam of the fast
path is :data:`smarig.sweep.point.SIM_PATHS`), :mod:`~smarig.sweep.store` keeps
the sweep directory and streams its tables, :mod:`~smarig.sweep.core`
dispatches batches to a :mod:`smarig.parallel` backend.
"""

from smarig.sweep.core import SweepResult, check_points, run_sweep
from smarig.sweep.point import SIM_PATHS, PointTask, SimOutcome, SimSettings, execute_point
from smarig.sweep.spec import Dist, Key, SweepError, SweepSpec, build_spec, parse_values
from smarig.sweep.store import SweepDir, read_table

__all__ = [
    "SIM_PATHS",
    "Dist",
    "Key",
    "PointTask",
    "SimOutcome",
    "SimSettings",
    "SweepDir",
    "SweepError",
    "SweepResult",
    "SweepSpec",
    "build_spec",
    "check_points",
    "execute_point",
    "parse_values",
    "read_table",
    "run_sweep",
]
