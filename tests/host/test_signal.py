import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal as sps

from smarig.errors import SmarigError
from smarig.signal import Calibration, StreamingButter, WireCalibration
from smarig.signal.filters import TimedEMA


def test_streaming_butter_matches_lfilter_with_steady_state_start():
    rng = np.random.default_rng(3)
    x = 1.5 + 0.01 * rng.standard_normal(400)
    f = StreamingButter(3, 2.0, 20.0)
    y = f.filter_array(x)
    b, a = sps.butter(3, 2.0, fs=20.0)
    ref, _ = sps.lfilter(b, a, x, zi=sps.lfilter_zi(b, a) * x[0])
    assert_allclose(y, ref, rtol=0, atol=1e-12)


def test_streaming_butter_attenuates_noise_and_passes_dc():
    rng = np.random.default_rng(4)
    x = 1.47 + 0.005 * rng.standard_normal(2000)
    y = StreamingButter().filter_array(x)
    assert abs(np.mean(y[100:]) - 1.47) < 5e-4
    # 2 Hz of a 10 Hz band: white noise std drops by ~sqrt(2/10) or better
    assert np.std(y[100:]) < 0.5 * np.std(x)


def test_streaming_butter_holds_through_nan():
    f = StreamingButter()
    f(1.5)
    v = f(1.5)
    assert f(math.nan) == v


def test_filter_rejects_cutoff_above_nyquist():
    with pytest.raises(Exception, match="Nyquist"):
        StreamingButter(3, 12.0, 20.0)


def test_resistance_eq_3_1():
    # 5 V supply, R = 1.5 ohm, shunt 1.1 ohm, 0.1 ohm MOSFET: I = 5/2.7
    i = 5 / 2.7
    v1, v2, v3 = 5.0, 5.0 - 1.5 * i, 0.1 * i
    assert Calibration.resistance(v1, v2, v3, 1.1) == pytest.approx(1.5, rel=1e-12)
    assert math.isnan(Calibration.resistance(5.0, 5.0, 5.0, 1.1))  # MOSFET off: no current


def test_counts_to_units():
    cal = Calibration(wires=(WireCalibration("a"),), load_n_per_v=2.0, load_zero_v=0.25)
    assert cal.volts(1023) == pytest.approx(5.0)
    assert cal.displacement_mm(1023, zero_v=4.0) == pytest.approx(1.0)
    assert cal.force_n(1023) == pytest.approx((5.0 - 0.25) * 2.0)


def test_timed_ema_is_the_first_order_lag_on_an_irregular_clock():
    """A step from 1 to 3: after any sampling the value is 3 - 2 exp(-t / tau), exactly."""
    rng = np.random.default_rng(4)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.2, 200))])
    e = TimedEMA(0.7)
    assert math.isnan(e.value)
    assert e.update(1.0, 0.0) == 1.0
    got = [e.update(3.0, float(ti)) for ti in t[1:]]
    np.testing.assert_allclose(got, 3.0 - 2.0 * np.exp(-t[1:] / 0.7), rtol=1e-12)
    assert e.t_s == t[-1]
    before = e.value
    assert e.update(10.0, t[-1] - 1.0) == before  # time going back moves nothing
    e.reset()
    assert e.update(5.0, 100.0) == 5.0  # after a reset the next sample is taken as is


def test_timed_ema_refuses_a_time_constant_that_is_not_positive():
    with pytest.raises(SmarigError, match="time constant"):
        TimedEMA(0.0)
