"""Model identification: fit the plant's parameters for one wire to recorded runs (docs/fitting.md).

Public API::

    from smarig.fit import load_run, fit, write_preset, text_report

    data = load_run("runs/2026...-profile")          # one wire's input and measurements
    result = fit([data], preset("ch6"))               # least squares, default free set
    write_preset(result, "mywire.yaml", base_name="ch6")

Modules: :mod:`~smarig.fit.data` (run -> FitData), :mod:`~smarig.fit.replay`
(duties through the plant), :mod:`~smarig.fit.space` (free parameters, bounds,
default set), :mod:`~smarig.fit.core` (least squares, uncertainties),
:mod:`~smarig.fit.output` (preset file with provenance), :mod:`~smarig.fit.report`
(text and figure), :mod:`~smarig.fit.synth` (synthetic run directories),
:mod:`~smarig.fit.loops` (the loops of a triangle profile as comparable figures).
See docs/fitting.md.
"""

from smarig.fit.core import FitResult, ParamEstimate, RunFit, fit
from smarig.fit.data import FitData, FitError, from_arrays, load_run
from smarig.fit.output import read_provenance, write_preset
from smarig.fit.replay import Replay, replay
from smarig.fit.report import text_report
from smarig.fit.space import default_free

__all__ = [
    "FitData",
    "FitError",
    "FitResult",
    "ParamEstimate",
    "Replay",
    "RunFit",
    "default_free",
    "fit",
    "from_arrays",
    "load_run",
    "read_provenance",
    "replay",
    "text_report",
    "write_preset",
]
