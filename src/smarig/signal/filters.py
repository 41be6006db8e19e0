"""Streaming (causal, sample-by-sample) filters for the control loop.

The thesis filters each wire's resistance with a third-order Butterworth
low-pass, 2 Hz cut-off at 20 Hz sampling (digest section 2). scipy designs the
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
            z = [zi * x for zi in self._zi_unit]
        b, a = self._b, self._a
        y = b[0] * x + z[0]
        n = len(z)
        for i in range(n - 1):
            z[i] = b[i + 1] * x + z[i + 1] - a[i + 1] * y
        z[n - 1] = b[n] * x - a[n] * y
        self._z = z
        self._y = y
        return y

    def filter_array(self, x: np.ndarray) -> np.ndarray:
        """Filter a whole array sample by sample (same result as streaming)."""
        return np.array([self(float(v)) for v in x])
