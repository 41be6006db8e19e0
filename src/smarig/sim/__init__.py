"""The emulated firmware behind ``sim://`` (docs/simulated-rig.md).

:mod:`smarig.sim.url` parses simulated-rig URLs (shared with ``avrsim://``);
:mod:`smarig.sim.firmware` emulates the smarig firmware of docs/protocol.md and
:mod:`smarig.sim.legacy` the thesis's original sketch, both driving the plant
model of :mod:`smarig.plant`.
"""
