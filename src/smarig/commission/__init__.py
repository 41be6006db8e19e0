"""Commissioning a rig: from new wires to the rig fragment PRFC and PRDFC recipes include.

See :mod:`smarig.commission.procedure` and docs/operating.md ("Commissioning").
"""

from smarig.commission.procedure import (
    Commissioner,
    CommissionError,
    CommissionResult,
    Interrupted,
    ladder_budget_s,
)

__all__ = ["CommissionError", "CommissionResult", "Commissioner", "Interrupted", "ladder_budget_s"]
