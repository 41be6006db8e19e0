"""Analysis of recorded or simulated runs: cycle criteria, phase resistances, tracking metrics.

:mod:`smarig.analysis.cycle` holds the thesis's latency and cycle criteria
(90 % rule for martensite start, flat-tail rule for martensite finish).
"""

from smarig.analysis.cycle import MS_FRACTION, CycleFigures, cycle_figures, noise_sigma

__all__ = ["MS_FRACTION", "CycleFigures", "cycle_figures", "noise_sigma"]
