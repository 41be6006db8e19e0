"""The emulated smarig firmware's sample tick and the plant's steps in one compiled call.

The sweeps' in-process fast path (:mod:`smarig.sweep.fast`) drives the
simulated rig frame by frame without a serial line. :class:`CompiledBoard`
takes a powered-up :class:`smarig.sim.firmware.SmarigFirmware` (the URL's
plant, settled, after its power-up frame) and does, per frame, in one call of
a numba-compiled function, what that emulation does in Python between two
frames of a host that answers every frame:

- the plant's step to the moment the host's duties arrive, with the duties in
  effect and the measurement-pulse windows folded in
  (:meth:`~smarig.sim.firmware.PlantDriver._run_plant`), the new duties, the
  watchdog's reference moved to that moment (a valid ``D`` command);
- the plant's step to the next sample tick, and the tick itself
  (:meth:`~smarig.sim.firmware.SmarigFirmware._sample`): watchdog check, pulse
  windows, each tap the rounded mean of three conversions with their noise,
  the laser and load-cell conversions;
- the series mechanics of the rig after each step (:meth:`smarig.plant.Rig.step`).

The arithmetic is the emulation's, operation for operation, and the sensor
noise is the rig's own stream (the same ``numpy`` generator, drawn in the
same order, in blocks of the same size), so the fields are the emulation's to
the last count (tests/sim/test_fastboard.py compares them frame by frame).
The plant's physics is :func:`smarig.plant.kernel.step_wires`, the same
compiled function the rig calls.

Covered: the smarig firmware with the measurement pulse on (the frames'
taps then never depend on the PWM phase draw); a board whose frame line can
reach the host before the next tick. Anything else: the Python emulation
(:func:`covers`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smarig.plant import kernel as _k
from smarig.sim.firmware import PULSE_US, US_PER_BYTE
from smarig.types import PWM_MAX, Flags

__all__ = ["CompiledBoard", "covers"]

_jit = _k._jit

# integer state (ist)
_NOW, _PLANT, _NEXT, _PERIOD, _CLOCK0, _SEQ, _WD_MS, _LAST_CMD, _WD_TRIP, _NOISE_I = range(10)
_NWIN, _FLAGS, _ARRIVE, _LAST_TICK, _NOISE_ON, _TOP, _WD_EVENT = range(10, 17)
_NI = 17
# float state (fst)
_DISP, _FORCE, _TS, _K, _F0, _SUPPLY, _RSH, _RDS, _RSER, _TAPN = range(10)
_LZ, _LMPV, _LN, _LMIN, _LMAX, _LDZ, _LDNPV, _LDN, _VREF = range(10, 19)
_NF = 19

_WATCHDOG, _PULSE, _BOOT = int(Flags.WATCHDOG), int(Flags.PULSE), int(Flags.BOOT)


@_jit
def _plant_to(P: Any, S: Any, E: Any, OUT: Any, ist: Any, fst: Any, duties: Any, win: Any,
              rs: Any, c0: Any, cdiff: Any, dbuf: Any, t_us: int) -> None:
    """``PlantDriver._run_plant(t_us)`` then ``Rig.step`` and its mechanics."""
    p = ist[_PLANT]
    if t_us <= p:
        return
    span = t_us - p
    n = duties.shape[0]
    for j in range(n):
        dbuf[j] = duties[j] / PWM_MAX
    for j in range(ist[_NWIN]):
        a = win[2 * j]
        b = win[2 * j + 1]
        lo = a if a > p else p
        hi = b if b < t_us else t_us
        if hi > lo:
            d = dbuf[j]
            dbuf[j] = d + (1.0 - d) * (hi - lo) / span
    dt = span * 1e-6
    _k.step_wires(P, S, E, OUT, dt, dbuf)
    fst[_TS] += dt
    su = 0.0
    sc = 0.0
    sdc = 0.0
    for k in range(n):
        rs[k] = OUT[k, 0]
        xi = OUT[k, 2]
        su += OUT[k, 3]
        cd = cdiff[k]
        sc += c0[k] + cd * xi
        sdc += cd * xi
    f0 = fst[_F0]
    kk = fst[_K]
    d = (su - f0 * sdc) / (1.0 + kk * sc)
    fst[_DISP] = d
    fst[_FORCE] = f0 + kk * d
    ist[_PLANT] = t_us


@_jit
def _count(v: float, top: int, vref: float) -> int:
    """``adc_count``: round (half to even, as Python's ``round``) and clip to 0..top."""
    c = int(np.rint(v * top / vref))
    return 0 if c < 0 else (top if c > top else c)


@_jit
def _digits(v: int) -> int:
    """Characters of ``b"%d" % v``."""
    n = 1
    if v < 0:
        v = -v
        n = 2
    while v >= 10:
        v //= 10
        n += 1
    return n


@_jit
def _draw(noise: Any, ist: Any) -> float:
    if ist[_NOISE_ON] == 0:
        return 0.0
    i = ist[_NOISE_I]
    ist[_NOISE_I] = i + 1
    return noise[i]


@_jit
def board_frame(P: Any, S: Any, E: Any, OUT: Any, ints: Any, floats: Any, noise: Any,
                finish: bool, tick: bool) -> int:
    """``finish``: the previous frame's duties (``new``) arrive (plant to the arrival, then
    the duties and the watchdog's reference); ``tick``: plant to the next tick and sample it
    into ``fields`` (and its line's arrival into ``ist[_ARRIVE]``). ``ints`` and ``floats``
    hold the board's integer and float arrays end to end (see :class:`CompiledBoard`).

    Returns twice the noise draws left in ``noise``, plus 1 when the watchdog tripped."""
    n = P.shape[0]
    ist = ints[:_NI]
    duties = ints[_NI:_NI + n]
    new = ints[_NI + n:_NI + 2 * n]
    win = ints[_NI + 2 * n:_NI + 4 * n]
    fields = ints[_NI + 4 * n:]
    fst = floats[:_NF]
    rs = floats[_NF:_NF + n]
    c0 = floats[_NF + n:_NF + 2 * n]
    cdiff = floats[_NF + 2 * n:_NF + 3 * n]
    dbuf = floats[_NF + 3 * n:_NF + 4 * n]
    n = duties.shape[0]
    if finish:
        arrive = ist[_ARRIVE]
        if arrive > ist[_NOW]:
            ist[_NOW] = arrive
        _plant_to(P, S, E, OUT, ist, fst, duties, win, rs, c0, cdiff, dbuf, arrive)
        for j in range(n):
            duties[j] = new[j]
        ist[_WD_TRIP] = 0
        ist[_LAST_CMD] = (ist[_NOW] - ist[_CLOCK0]) // 1000
    if not tick:
        return 2 * (noise.shape[0] - ist[_NOISE_I])
    t = ist[_NEXT]
    _plant_to(P, S, E, OUT, ist, fst, duties, win, rs, c0, cdiff, dbuf, t)
    ist[_NOW] = t
    # SmarigFirmware._sample
    ist[_LAST_TICK] = t
    ist[_NEXT] = t + ist[_PERIOD]
    t_ms = (t - ist[_CLOCK0]) // 1000
    seq = ist[_SEQ]
    flags = ist[_FLAGS] | (_BOOT if seq == 0 else 0)
    ist[_WD_EVENT] = 0
    if ist[_WD_TRIP] == 0 and t_ms - ist[_LAST_CMD] >= ist[_WD_MS]:
        ist[_WD_TRIP] = 1
        ist[_WD_EVENT] = 1
        for j in range(n):
            duties[j] = 0
    if ist[_WD_TRIP] != 0:
        flags |= _WATCHDOG
    fields[0] = seq
    fields[1] = t_ms % 4294967296
    flags |= _PULSE
    for j in range(n):
        win[2 * j] = t + j * PULSE_US
        win[2 * j + 1] = t + (j + 1) * PULSE_US
    ist[_NWIN] = n
    top = ist[_TOP]
    vref = fst[_VREF]
    supply = fst[_SUPPLY]
    rsh = fst[_RSH]
    rds = fst[_RDS]
    rser = fst[_RSER]
    s = fst[_TAPN]
    for k in range(n):
        # Rig.taps_volts(k, True), three times; each tap the rounded mean (SmarigFirmware)
        r = rs[k]
        i = supply / (r + rsh + rds + rser)
        v1 = supply - i * rser
        v3 = i * rds
        v2 = v3 + i * rsh
        s1 = 0
        s2 = 0
        s3 = 0
        for _ in range(3):
            x = v1 + s * _draw(noise, ist)
            y = v2 + s * _draw(noise, ist)
            z = v3 + s * _draw(noise, ist)
            s1 += _count(x, top, vref)
            s2 += _count(y, top, vref)
            s3 += _count(z, top, vref)
        fields[3 + 3 * k] = (s1 + 1) // 3
        fields[4 + 3 * k] = (s2 + 1) // 3
        fields[5 + 3 * k] = (s3 + 1) // 3
    v = fst[_LZ] + fst[_DISP] * 1e3 / fst[_LMPV] + fst[_LN] * _draw(noise, ist)
    v = fst[_LMIN] if v < fst[_LMIN] else (fst[_LMAX] if v > fst[_LMAX] else v)
    m = 3 + 3 * n
    fields[m] = _count(v, top, vref)
    v = fst[_LDZ] + fst[_FORCE] / fst[_LDNPV] + fst[_LDN] * _draw(noise, ist)
    v = 0.0 if v < 0.0 else (vref if v > vref else v)
    fields[m + 1] = _count(v, top, vref)
    for j in range(n):
        fields[m + 2 + j] = duties[j]
    fields[2] = flags
    ist[_SEQ] = seq + 1
    ist[_FLAGS] = 0
    # the line "F,<fields>*CRC16\r\n" reaches the host when its last byte has been sent
    nbytes = 2 + fields.shape[0] - 1 + 7
    for j in range(fields.shape[0]):
        nbytes += _digits(fields[j])
    ist[_ARRIVE] = t + n * PULSE_US + int(np.rint(nbytes * US_PER_BYTE))
    return 2 * (noise.shape[0] - ist[_NOISE_I]) + ist[_WD_EVENT]


@_jit
def board_frame2(P: Any, S: Any, E: Any, OUT: Any, ints: Any, floats: Any, noise: Any,
                 d0: int, d1: int) -> int:
    """:func:`board_frame` of a two-wire board with the previous frame's duties ``d0, d1``
    arriving first (``finish`` and ``tick``): the duties as arguments, not through ``new``."""
    n = P.shape[0]
    new = ints[_NI + n:_NI + 2 * n]
    new[0] = d0
    new[1] = d1
    return board_frame(P, S, E, OUT, ints, floats, noise, True, True)


def _entry_point(fn: Any) -> Any:
    """The compiled function of numba dispatcher ``fn`` once it has its one signature: called
    directly it skips the dispatcher's type resolution, about a microsecond of every call
    (its arguments' types never change here). ``fn`` itself without numba."""
    try:
        sigs = fn.signatures
        return fn.overloads[sigs[0]].entry_point if len(sigs) == 1 else fn
    except (AttributeError, KeyError, IndexError):
        return fn


def _max_line_bytes(n: int) -> int:
    """The longest frame line of an ``n``-wire board (``seq`` and ``t_ms`` at 2**32 - 1)."""
    return 2 + 10 + 1 + 10 + 1 + 2 + 1 + (3 * n) * 5 + 2 * 5 + n * 4 - 1 + 7


def covers(dev: Any) -> bool:
    """Whether :class:`CompiledBoard` runs ``dev`` (a :class:`~smarig.sim.firmware.SmarigFirmware`
    after power-up): the pulse on, and every frame's line sent before the next tick."""
    n = dev.n_wires
    last = n * PULSE_US + math.ceil(_max_line_bytes(n) * US_PER_BYTE)
    return bool(dev.pulse) and dev._gain is not None and last < dev.period_us


class CompiledBoard:
    """The board of ``dev`` from its next tick on (module docstring).

    ``dev`` is a powered-up :class:`smarig.sim.firmware.SmarigFirmware` over a
    :class:`smarig.plant.Rig`, with the host's start-up settings applied and no
    line waiting; the board takes over its clock, duties and the rig's state and
    noise stream (``dev`` is not to be stepped after). :meth:`frame` runs to the
    next tick and gives its fields; :meth:`command` delivers the duties the host
    answered with (or :meth:`frame` does, given them, in the same call); :meth:`sync` writes the state back into ``dev`` and its rig
    (and :meth:`truth` is the rig's truth now).
    """

    def __init__(self, dev: Any) -> None:
        if not covers(dev):
            raise ValueError("CompiledBoard: the board needs the pulse on and a rate whose "
                             "lines fit between two ticks")
        rig = dev.plant
        p = rig.params
        n = dev.n_wires
        self.dev, self.rig, self.n = dev, rig, n
        m = 3 + 3 * n + 2 + n
        self.ints = np.zeros(_NI + 4 * n + m, dtype=np.int64)
        self.floats = np.zeros(_NF + 4 * n)
        ist, fst = self.ints[:_NI], self.floats[:_NF]
        self.ist, self.fst = ist, fst
        self.duties = self.ints[_NI:_NI + n]
        self.new = self.ints[_NI + n:_NI + 2 * n]
        self.win = self.ints[_NI + 2 * n:_NI + 4 * n]
        self.fields = self.ints[_NI + 4 * n:]
        self.rs = self.floats[_NF:_NF + n]
        ist[_NOW], ist[_PLANT], ist[_NEXT] = dev.now_us, dev._plant_us, dev._next_tick_us
        ist[_PERIOD], ist[_CLOCK0], ist[_SEQ] = dev.period_us, dev._clock0_us, dev.seq
        ist[_WD_MS], ist[_LAST_CMD] = dev.watchdog_ms, dev._last_cmd_ms
        ist[_WD_TRIP], ist[_FLAGS] = int(dev._wd_tripped), dev._flags
        ist[_LAST_TICK], ist[_TOP] = dev._last_tick_us, dev._gain[0]
        wins = dev._pulse_windows
        ist[_NWIN] = len(wins)
        for j, (a, b) in enumerate(wins):
            self.win[2 * j], self.win[2 * j + 1] = a, b
        self.duties[:] = dev.duties
        fst[_DISP], fst[_FORCE], fst[_TS] = rig._disp_m, rig._force_n, rig.t_s
        fst[_K], fst[_F0] = rig._k, rig._f0
        fst[_SUPPLY], fst[_RSH], fst[_RDS] = p.supply_v, p.r_shunt_ohm, p.r_ds_on_ohm
        fst[_RSER], fst[_TAPN] = p.r_series_ohm, p.tap_noise_v
        fst[_LZ], fst[_LMPV], fst[_LN] = p.laser_zero_v, p.laser_mm_per_v, p.laser_noise_v
        fst[_LMIN], fst[_LMAX] = p.laser_min_v, p.laser_max_v
        fst[_LDZ], fst[_LDNPV], fst[_LDN] = p.load_zero_v, p.load_n_per_v, p.load_noise_v
        fst[_VREF] = dev._gain[1]
        self.rs[:] = rig._r
        self.floats[_NF + n:_NF + 2 * n] = rig._c0
        self.floats[_NF + 2 * n:_NF + 3 * n] = rig._cdiff
        nz = rig._noise
        self._nz = nz
        ist[_NOISE_ON] = int(nz.enabled)
        self.noise = np.array(nz._buf[nz._i:], dtype=np.float64)
        self._need = 9 * n + 2 if nz.enabled else 0  # noise draws of one frame
        self._left = len(self.noise)
        self._plant = (rig._P, rig._S, rig._E, rig._OUT)
        self._wires = range(n)
        self._fn: Any = board_frame
        self._fn2: Any = board_frame2

    def _refill(self) -> None:
        """Keep the draws of the next frame ready: the rest of the block, then the rig's
        generator's next blocks (the same draws, in the same order, as NoiseSource)."""
        i = int(self.ist[_NOISE_I])
        nz = self._nz
        parts = [self.noise[i:]]
        left = len(self.noise) - i
        while left < self._need:
            parts.append(nz._rng.standard_normal(nz._block))
            left += nz._block
        self.noise = np.concatenate(parts)
        self.ist[_NOISE_I] = 0
        self._left = len(self.noise)

    def frame(self, duties: Any = None) -> list[int]:
        """Deliver ``duties`` first when given (:meth:`command`, in the same compiled call),
        then run to the next tick: its fields (``seq, t_ms, flags, taps..., disp, load,
        duties...``), as :meth:`smarig.sim.firmware.SmarigFirmware._sample` gives them."""
        if self._left < self._need:
            self._refill()
        P, S, E, OUT = self._plant
        if duties is None:
            got = self._fn(P, S, E, OUT, self.ints, self.floats, self.noise, False, True)
        elif self.n == 2:  # the common rig: the duties as arguments
            fn2 = self._fn2
            got = fn2(P, S, E, OUT, self.ints, self.floats, self.noise, duties[0], duties[1])
            if fn2 is board_frame2:
                self._fn2 = _entry_point(board_frame2)
        else:
            new = self.new
            for j in self._wires:
                new[j] = duties[j]
            got = self._fn(P, S, E, OUT, self.ints, self.floats, self.noise, True, True)
        if self._fn is board_frame:
            self._fn = _entry_point(board_frame)
        self._left = got >> 1
        if got & 1:
            from smarig.sim.firmware import log

            log.info("watchdog tripped at t=%d ms (last command at %d ms)",
                     int(self.fields[1]), int(self.ist[_LAST_CMD]))
        out: list[int] = self.fields.tolist()
        return out

    def command(self, duties: Any) -> None:
        """The host's answer to the last frame, ``duties`` (0..255 per wire), arrives when
        that frame's line has been sent: the plant runs to then, and the duties apply."""
        new = self.new
        for j in self._wires:
            new[j] = duties[j]
        P, S, E, OUT = self._plant
        self._fn(P, S, E, OUT, self.ints, self.floats, self.noise, True, False)

    @property
    def now_us(self) -> int:
        """The device clock, µs."""
        return int(self.ist[_NOW])

    def _sync_rig(self) -> None:
        rig, fst = self.rig, self.fst
        rig._disp_m, rig._force_n = float(fst[_DISP]), float(fst[_FORCE])
        rig.t_s = float(fst[_TS])
        rig._r = self.rs.tolist()  # the floats float(x) gives

    def sync(self) -> None:
        """Write the board's state back into the firmware emulation and its rig."""
        ist, dev = self.ist, self.dev
        dev.now_us, dev._plant_us = int(ist[_NOW]), int(ist[_PLANT])
        dev._next_tick_us, dev._last_tick_us = int(ist[_NEXT]), int(ist[_LAST_TICK])
        dev.seq, dev._last_cmd_ms = int(ist[_SEQ]), int(ist[_LAST_CMD])
        dev._wd_tripped, dev._flags = bool(ist[_WD_TRIP]), int(ist[_FLAGS])
        w = self.win
        dev._pulse_windows = [(int(w[2 * j]), int(w[2 * j + 1])) for j in range(int(ist[_NWIN]))]
        dev.duties = [int(d) for d in self.duties]
        self._sync_rig()
        nz = self._nz
        nz._buf = self.noise.tolist()
        nz._i = int(ist[_NOISE_I])

    def truth(self) -> Any:
        """The rig's :meth:`~smarig.plant.Rig.truth` now."""
        self._sync_rig()
        return self.rig.truth()
