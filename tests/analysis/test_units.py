"""Small units: energy without a measurement pulse, compare's baseline pooling, eq. 4-8."""

from __future__ import annotations

import numpy as np
import pytest
from simruns import write_run
from test_synthetic import DT, OFF, ON, cycle_trace, duty_of, taps

from smarig.analysis.compare import compare_runs, improvement_pct
from smarig.analysis.energy import cycle_energy_j
from smarig.errors import AnalysisError
from smarig.record import read_run


def test_eq_4_8_thesis_numbers():
    # thesis: 54.5 s binary against 39.8 s PRFC is 27.0 % (the thesis rounds to 27.1 %)
    assert improvement_pct(54.5, 39.8) == pytest.approx(26.97, abs=0.01)
    with pytest.raises(AnalysisError):
        improvement_pct(0.0, 1.0)


def test_energy_without_pulse_uses_the_nearest_on_reading(tmp_path):
    """Pulse off: the taps show current only while the PWM is on; off samples borrow that reading."""
    t = np.round(np.arange(0.0, 20.0 + DT / 2, DT), 6)
    duty = duty_of(t, ON, OFF)[:, None] // 2  # half duty: 127
    v = taps(len(t), 1)
    off = duty[:, 0] == 0
    v[off] = 5.0  # MOSFET off: all three taps at the supply
    d = write_run(tmp_path / "run", t, ["sma1"], taps_v=v, duty_cmd=duty, disp_mm=np.zeros_like(t))
    assert cycle_energy_j(read_run(d), "sma1", 0.0, 20.0) == pytest.approx(
        6.0 * 127 / 255 * (OFF - ON), rel=1e-9
    )


def _run(path, t, on, off):
    return read_run(write_run(path, t, ["sma1"], taps_v=taps(len(t), 1), duty_cmd=duty_of(t, on, off)[:, None],
                              disp_mm=cycle_trace(t, on), events=[(on, "sma1", "heat_on"), (off, "sma1", "heat_off")]))  # fmt: skip


def test_compare_pools_baseline_runs(tmp_path):
    t = np.round(np.arange(0.0, 45.0 + DT / 2, DT), 6)
    a = _run(tmp_path / "a", t, ON, OFF)
    b = _run(tmp_path / "b", t, ON + 2.0, OFF + 2.0)  # same cycle, 2 s later
    cmp = compare_runs([a, b], n_baseline=1)
    (imp,) = cmp.improvements
    assert imp["improvement_pct"] == pytest.approx(0.0, abs=0.3)  # same cycle shape
    assert cmp.runs[1]["heat_start_s"] == pytest.approx(ON + 2.0)
    with pytest.raises(AnalysisError, match="at least 2 runs"):
        compare_runs([a])
    with pytest.raises(AnalysisError, match="baseline runs"):
        compare_runs([a, b], n_baseline=2)
