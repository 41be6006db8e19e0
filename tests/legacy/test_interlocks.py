"""The two interlocks the legacy mode needs: bad-line rate and a wire with no resistance."""

from __future__ import annotations

import math

import pytest

from smarig.errors import InterlockTripped
from smarig.recipe.schema import InterlockCfg
from smarig.runner.interlocks import Interlocks


def test_no_resistance_trips_only_on_measured_frames():
    il = Interlocks(InterlockCfg(r_out_of_range_s=1.0), ["sma1"])
    nan = (math.nan,)
    for i in range(100):  # no pulse, duty 0: no current, nothing to say
        il.check(i * 0.05, (0,), nan, measured=False, r_raw=nan)
    il.check(5.0, (0,), (1.4,), measured=True, r_raw=(1.4,))
    for i in range(21):  # 1.0 s of measured frames without current: not yet
        il.check(5.05 + i * 0.05, (0,), nan, measured=True, r_raw=nan)
    with pytest.raises(InterlockTripped, match="no_resistance: no current measured in sma1"):
        il.check(6.10, (0,), nan, measured=True, r_raw=nan)


def test_bad_lines_over_a_window_and_mostly_bad_at_once():
    cfg = InterlockCfg(max_bad_line_fraction=0.1, bad_line_window=50)
    il = Interlocks(cfg, ["sma1"])
    for n in range(1, 200):  # 1 bad line in 20: under the limit
        il.check_lines(n, n // 20)
    il2 = Interlocks(cfg, ["sma1"])
    with pytest.raises(InterlockTripped, match="interlock bad_lines"):
        for n in range(1, 200):  # 1 in 5
            il2.check_lines(n, n // 5)
    il3 = Interlocks(cfg, ["sma1"])
    il3.check_lines(5, 4)  # too few lines to judge
    with pytest.raises(InterlockTripped, match="6 of the device's last 10 lines"):
        il3.check_lines(10, 6)
