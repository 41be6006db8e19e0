"""Streaming (causal, sample-by-sample) filters for the control loop.

The thesis filters each wire's resistance with a third-order Butterworth
low-pass, 2 Hz cut-off at 20 Hz sampling (the thesis's choice). scipy designs the
filter; the per-sample update is a direct-form II transposed step written out
for scalars, because calling ``scipy.signal.lfilter`` for one sample at a time
costs ~20 µs of overhead per call, more than the rest of the host loop.
The result is checked against ``lfilter`` on the same input in the tests.
"""

from __future__ import annotations

import math

import numpy as np

from smarig.errors import SmarigError


class StreamingButter:
    """Causal Butterworth low-pass filter of one scalar stream.

    Parameters
    ----------
    order : int
        Filter order (thesis: 3).
    cutoff_hz : float, Hz
        -3 dB frequency (thesis: 2 Hz).
    fs_hz : float, Hz
        Sample rate (thesis: 20 Hz).

    Notes
    -----
    The state is initialised on the first finite sample to the steady state
    for that value (``scipy.signal.lfilter_zi``), so the output starts at the
    first reading instead of ringing up from zero. A non-finite input (no
    resistance available, e.g. duty 0 without the measurement pulse) leaves
    the state untouched and returns the last output.
    """

    def __init__(self, order: int = 3, cutoff_hz: float = 2.0, fs_hz: float = 20.0) -> None:
        if not 0 < cutoff_hz < fs_hz / 2:
            raise SmarigError(
                f"filter cut-off must be between 0 and the Nyquist frequency {fs_hz / 2:g} Hz, "
                f"got {cutoff_hz:g} Hz"
            )
        if order < 1:
            raise SmarigError(f"filter order must be >= 1, got {order}")
        # scipy.signal is imported here, not at module level: it takes 1-3 s to import,
        # and every smarig command (even --help) imports this module through the runner.
        from scipy import signal as sps

        b, a = sps.butter(order, cutoff_hz, btype="low", fs=fs_hz)
        self.order = order
        self.cutoff_hz = cutoff_hz
        self.fs_hz = fs_hz
        self._b = [float(x) for x in b]
        self._a = [float(x) for x in a]
        self._zi_unit = [float(x) for x in sps.lfilter_zi(b, a)]
        self._z: list[float] | None = None
        self._y = math.nan

    @property
    def value(self) -> float:
        """Last output (nan before the first finite input)."""
        return self._y

    def reset(self) -> None:
        self._z = None
        self._y = math.nan

    def __call__(self, x: float) -> float:
        """Filter one sample and return the filtered value."""
        if not math.isfinite(x):
            return self._y
        z = self._z
        if z is None:
            z = self._z = [zi * x for zi in self._zi_unit]
        b, a = self._b, self._a
        y = b[0] * x + z[0]
        n = len(z)
        if n == 3:  # the thesis's order, written out (the same operations as the loop)
            z[0] = b[1] * x + z[1] - a[1] * y
            z[1] = b[2] * x + z[2] - a[2] * y
            z[2] = b[3] * x - a[3] * y
        else:
            for i in range(n - 1):
                z[i] = b[i + 1] * x + z[i + 1] - a[i + 1] * y
            z[n - 1] = b[n] * x - a[n] * y
        self._y = y
        return y

    def filter_array(self, x: np.ndarray) -> np.ndarray:
        """Filter a whole array sample by sample (same result as streaming)."""
        return np.array([self(float(v)) for v in x])


def ema_alpha(dt_s: float, tau_s: float) -> float:
    """Weight of a new sample in an exponential moving average of time constant ``tau_s``
    (s) taken ``dt_s`` (s) after the previous one: ``1 - exp(-dt / tau)``; a negative
    ``dt_s`` counts as 0 (the sample then moves nothing)."""
    return 1.0 - math.exp(-max(dt_s, 0.0) / tau_s)


class TimedEMA:
    """Exponential moving average of one stream sampled on an irregular clock.

    Each :meth:`update` moves the value toward the new sample by
    :func:`ema_alpha` of the time since the previous update, so the smoothing is
    a time constant in seconds whatever the sample rate: the discrete form of
    ``tau dy/dt = x - y``.

    Parameters
    ----------
    tau_s : float, s
        Time constant (> 0).

    Attributes
    ----------
    value : float
        The average (nan before the first update or after :meth:`reset`).
    t_s : float, s
        Time of the last update (nan before the first).

    Examples
    --------
    >>> e = TimedEMA(1.0)
    >>> e.update(2.0, 0.0)      # the first sample is taken as is
    2.0
    >>> round(e.update(3.0, 1.0), 6)   # one time constant later: 1 - 1/e of the way
    2.632121
    """

    __slots__ = ("tau_s", "value", "t_s")

    def __init__(self, tau_s: float) -> None:
        if not tau_s > 0:
            raise SmarigError(f"EMA time constant must be > 0 s, got {tau_s!r}")
        self.tau_s = tau_s
        self.value = math.nan
        self.t_s = math.nan

    def reset(self) -> None:
        """Forget the history: the next sample is taken as is."""
        self.value = math.nan
        self.t_s = math.nan

    def update(self, x: float, t_s: float) -> float:
        """Add sample ``x`` taken at ``t_s`` (s) and return the average."""
        v = self.value
        if not math.isfinite(v):
            self.value = v = x
        else:
            t0 = self.t_s
            if math.isfinite(t0):  # ema_alpha(t_s - t0, tau_s), written out
                dt = t_s - t0
                a = 1.0 - math.exp(-(0.0 if 0.0 > dt else dt) / self.tau_s)
            else:
                a = 1.0
            self.value = v = v + (x - v) * a
        self.t_s = t_s
        return v
