"""The in-process fast path of a simulated sweep point: no serial line, no protocol.

:func:`simulate_fast` runs a recipe on the same simulated rig as ``sim://``
(the URL's plant, settled the same way, :func:`smarig.sim.protocol_sim.build_device`)
and the same emulated firmware's sample tick (watchdog, measurement-pulse
windows, the taps' averaged conversions: :meth:`smarig.sim.firmware.SmarigFirmware._sample`,
compiled: :mod:`smarig.sim.fastboard`), but hands each tick's fields to the run's
:class:`smarig.runner.frame.FrameProcessor` directly, under the names of a
:class:`~smarig.types.Frame`'s fields. What it leaves out is what sits
between the two on a port: formatting the line and its CRC, the virtual
serial port, the link's reader thread and parser, the command's formatting and
parsing. The run's record (frames.csv, events.csv, run.yaml, summary.json) is
written by the same :class:`smarig.record.RunWriter`, so analysis reads it as
any run.

Timing, as on ``sim://`` in virtual time: a frame reaches the host when its
last byte has been sent (the tick, the wires' pulses, then the line at 115200
baud), and the host's duties take effect at that moment; the device watchdog
and the heat budget run as on the port. Start: the run's first frame is the
frame after the board's power-up frame (after the URL's settle), as on
``sim://``, where the runner's hello exchange takes the power-up frame.

Not covered (use ``--via-port``): the legacy sketch (``firmware=legacy``),
``realtime=1``, ``vanish_s``, a board reset, transport faults.
"""

from __future__ import annotations

import gc
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from smarig.errors import InterlockTripped, SmarigError
from smarig.sim.firmware import PULSE_US, US_PER_BYTE, SmarigFirmware
from smarig.types import Flags


class _FieldsBoard(SmarigFirmware):
    """The smarig firmware emulation whose ticks keep their fields instead of sending a line."""

    last: list[int] | None = None

    def _tick(self, tick: int) -> None:
        self.last = self._sample(tick)


class _EmulatedBoard:
    """:class:`~smarig.sim.fastboard.CompiledBoard`'s interface over the Python emulation
    (a rig the compiled board does not cover: the pulse off, lines longer than a period)."""

    def __init__(self, dev: _FieldsBoard) -> None:
        self.dev = dev
        self._arrive = dev.now_us

    def frame(self, duties: list[int] | None = None) -> list[int]:
        if duties is not None:
            self.command(duties)
        dev = self.dev
        tick = dev._next_tick_us
        dev.run_until(tick)
        f = dev.last
        assert f is not None
        self._arrive = tick + dev.n_wires * PULSE_US + round(_line_bytes(f) * US_PER_BYTE)
        return f

    def command(self, duties: list[int]) -> None:
        dev, arrive = self.dev, self._arrive
        dev.run_until(arrive)
        dev._run_plant(arrive)  # sim:// steps the plant to each line's end, too
        if duties != dev.duties:
            dev.duties = list(duties)
        dev._wd_tripped = False
        dev._last_cmd_ms = dev.millis()

    @property
    def now_us(self) -> int:
        return self.dev.now_us

    def sync(self) -> None:
        pass

    def truth(self) -> Any:
        plant: Any = getattr(self.dev, "plant")  # noqa: B009 - a Rig, untyped on the device
        return plant.truth()


class _FrameFields:
    """One frame's fields under :class:`~smarig.types.Frame`'s attribute names, for
    :meth:`smarig.runner.frame.FrameProcessor.step`. One object serves every frame of a
    run (step reads its frame and keeps nothing of it): building a frozen ``Frame`` per
    frame cost about as much as the compiled board's whole tick."""

    __slots__ = ("seq", "t_ms", "flags", "taps", "disp", "load", "duties")

    seq: int
    t_ms: int
    flags: Flags | int
    taps: tuple[tuple[int, int, int], ...]
    disp: int
    load: int
    duties: tuple[int, ...]


def _taps_of(n: int) -> Any:
    """``fields -> ((c1, c2, c3), ...)`` of an ``n``-wire frame (1..3), written out."""
    if n == 1:
        return lambda f: ((f[3], f[4], f[5]),)
    if n == 2:
        return lambda f: ((f[3], f[4], f[5]), (f[6], f[7], f[8]))
    if n == 3:
        return lambda f: ((f[3], f[4], f[5]), (f[6], f[7], f[8]), (f[9], f[10], f[11]))
    return lambda f: tuple(zip(f[3 : 3 + 3 * n : 3], f[4 : 3 + 3 * n : 3],
                               f[5 : 3 + 3 * n : 3], strict=True))  # fmt: skip


def covers(settings: Any) -> bool:
    """Whether the fast path runs the rig of ``settings`` (else: through the port)."""
    port = settings.port
    return (
        str(port.get("firmware", "smarig")) == "smarig"
        and str(port.get("realtime", "0")) in ("0", "False", "false")
        and port.get("vanish_s") in (None, "")
    )


def _line_bytes(fields: list[int]) -> int:
    """Length of the frame line the firmware would send for ``fields`` (with CRC and CRLF)."""
    return 2 + sum(len(b"%d" % v) for v in fields) + len(fields) - 1 + 7


class _MemoryRecord:
    """A run's record kept in memory, in the form :func:`smarig.record.read_run` gives it.

    The same rows, events, meta and summary a :class:`~smarig.record.RunWriter`
    writes; float cells rounded to the 6 significant digits frames.csv holds, so
    the analysis sees the numbers it would read back from the files.
    """

    def __init__(self, path: Path, wires: list[str], extra: tuple[str, ...] = ()) -> None:
        from smarig.record import frame_columns

        self.path = path
        self.wires = wires
        self.columns = frame_columns(wires, extra)
        self.rows: list[tuple[Any, ...]] = []
        append = self.rows.append

        def row(cells: list[Any]) -> None:
            # kept as a tuple: a tuple of numbers, strings and None is dropped from the
            # garbage collector's tracking, so the run's ten thousand rows do not make
            # its full collections (tens of ms each) come and walk them
            append(tuple(cells))

        self.row = row  # one frame's row
        self.events: list[dict[str, Any]] = []
        self.meta: dict[str, Any] = {}

    def write_meta(self, meta: dict[str, Any]) -> None:
        self.meta = meta

    def event(self, t_s: float, wire: str, kind: str, detail: str = "") -> None:
        self.events.append({"t_s": float(f"{t_s:.6g}"), "wire": wire, "kind": kind,
                            "detail": detail})

    def close(self, summary: dict[str, Any]) -> dict[str, Any]:
        return summary

    def run_data(self, summary: dict[str, Any]) -> Any:
        import numpy as np

        from smarig.record import RunData
        from smarig.record.reader import STRING_COLUMNS, STRING_SUFFIXES

        cols: dict[str, Any] = {}
        # the transposition makes an iterator per row, all alive at once: with the collector
        # on, they would be promoted through its generations and bring on a full collection
        # (walking every object of the process, tens of ms); they hold no cycles
        was = gc.isenabled()
        gc.disable()
        try:
            by_col = list(zip(*self.rows, strict=True)) if self.rows else [()] * len(self.columns)
        finally:
            if was:
                gc.enable()
        for name, vals in zip(self.columns, by_col, strict=True):
            if name in STRING_COLUMNS or name.endswith(STRING_SUFFIXES):
                if set(map(type, vals)) <= {str}:
                    cols[name] = np.array(vals, dtype=str)
                else:
                    cols[name] = np.array(["" if v is None else str(v) for v in vals], dtype=str)
                continue
            if vals and type(vals[0]) is int:
                a = np.array(vals)
                if a.dtype == np.int64:  # ints only (a float would make it float64)
                    cols[name] = a.astype(float)
                    continue
            elif vals and vals[0] is None and vals.count(None) == len(vals):
                cols[name] = np.full(len(vals), np.nan)  # empty cells only (as None -> nan)
                continue
            a = np.array(vals, dtype=float)  # None -> nan
            # a column holding any float is written with %.6g; ints are written as they are
            if vals and (isinstance(vals[0], float)
                         or any(issubclass(t, float) for t in set(map(type, vals)))):
                a = _six_digits(a)
            cols[name] = a
        return RunData(self.path, cols, self.meta, summary, self.events, list(self.wires))


def _six_digits(a: Any) -> Any:
    """``a`` rounded to 6 significant digits (as frames.csv's ``%.6g`` keeps them)."""
    import numpy as np

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        mag = np.floor(np.log10(np.abs(a)))
        mag[~np.isfinite(mag)] = 0.0
        e = 5.0 - mag  # whole numbers, a few distinct ones: 10.0 ** e from a table of them
        lo = e.min() if e.size else 0.0
        hi = e.max() if e.size else 0.0
        if hi - lo < 1000.0:
            scale = (10.0 ** np.arange(lo, hi + 1.0))[(e - lo).astype(np.intp)]
        else:
            scale = 10.0 ** e
        return np.where(np.isfinite(a) & (a != 0.0), np.round(a * scale) / scale, a)


def simulate_fast(loaded: Any, settings: Any, out_dir: Path, record: bool = True) -> Any:
    """Run ``loaded`` in process on the rig of ``settings``; see the module docstring.

    ``record=False`` keeps the run in memory (no run directory: the sweeps do so
    when the runs are not kept), else it is written under ``out_dir/run``.
    Returns a :class:`smarig.sweep.point.SimOutcome` like :func:`~smarig.sweep.point.simulate_via_port`.
    """
    from smarig import __version__
    from smarig.record import RunWriter, read_run
    from smarig.runner.frame import FrameProcessor
    from smarig.runner.interlocks import DeviceClock
    from smarig.runner.loop import FAILED_STATES, complete_sim_url
    from smarig.sim.fastboard import CompiledBoard
    from smarig.sim.fastboard import covers as board_covers
    from smarig.sim.protocol_sim import Serial as SimSerial
    from smarig.sim.protocol_sim import build_device
    from smarig.sweep.point import SimOutcome, _TruthProbe, sim_url

    recipe = loaded.recipe
    rig = recipe.rig
    url = complete_sim_url(sim_url(settings, out_dir / "presets"), loaded)
    opts = SimSerial().from_url(url)
    if opts["firmware"] != "smarig" or opts["realtime"] or opts["vanish_s"] is not None:
        raise SmarigError(
            f"{url}: the fast path runs the smarig firmware in virtual time only; use --via-port"
        )
    dev = build_device(opts, firmware=_FieldsBoard)
    # the board's hello reply as sim:// gives it to the runner: before the runner's
    # start-up commands (its power-up rate, watchdog and pulse)
    h = dev.hello()
    wires = recipe.wire_names()
    n, n_dev = len(wires), dev.n_wires
    # the runner's start-up commands, applied as the firmware applies them
    dev.rate_hz = rig.sample_rate_hz
    dev.period_us = round(1_000_000 / rig.sample_rate_hz)
    dev.watchdog_ms = rig.watchdog_ms
    dev.pulse = rig.pulse
    # sim:// answers the runner's hello after the power-up frame, and the runner's
    # clock starts at the next one: the power-up frame is not part of the run
    dev.run_until(dev._next_tick_us)
    dev.last = None
    proc = FrameProcessor.from_recipe(loaded)
    controller = proc.controller
    duration = recipe.duration_s
    run_dir = out_dir / "run"
    writer: Any = (RunWriter(run_dir, wires, extra=proc.extra_columns) if record
                   else _MemoryRecord(run_dir, wires, proc.extra_columns))
    writer.write_meta({
        "smarig_version": __version__, "mode": loaded.mode, "port": url,
        "start_time": None, "command": ["smarig", "sweep", "(fast path)"],
        "recipe_file": str(loaded.path) if loaded.path else None, "duration_s": duration,
        "wires": list(wires), "protocol": "smarig",
        "hello": {"firmware": h.firmware, "firmware_version": h.firmware_version,
                  "protocol_version": h.protocol_version, "n_wires": h.n_wires,
                  "rate_hz": h.rate_hz, "watchdog_ms": h.watchdog_ms, "pulse": h.pulse,
                  "pulse_us": h.pulse_us, "pins": dict(h.pins), "legacy": False},
        "recipe": loaded.data, "fast_path": True,
    })  # fmt: skip
    board: Any = CompiledBoard(dev) if board_covers(dev) else _EmulatedBoard(dev)
    probe = _TruthProbe(wires)
    probe.link = SimpleNamespace(port=SimpleNamespace(plant=board))  # board.truth()
    snap = SimpleNamespace(states=(), t_s=0.0)
    clock = DeviceClock(url, realtime=False)
    pad = [0] * (n_dev - n)
    i = 3 + 3 * n_dev
    t0 = time.monotonic()
    frames, t_s, n_events = 0, 0.0, 0
    status, reason, interlock = "failed", "internal error", None
    step_of = proc.step
    row = writer.row
    taps_of = _taps_of(n_dev)
    frame = _FrameFields()
    pending: Any = None  # duties not yet delivered (they go with the next tick)
    seen: Any = None  # the states on_frame last looked at
    try:
        while True:
            f = board.frame(pending)
            pending = None
            # the flags as the int they are (step reads int(frame.flags) only)
            frame.seq, frame.t_ms, frame.flags, frame.taps = f[0], f[1], f[2], taps_of(f)
            frame.disp, frame.load, frame.duties = f[i], f[i + 1], tuple(f[i + 2 :])
            t_s = clock.update(f[0], f[1], 0.0)
            step = step_of(frame, t_s)  # type: ignore[arg-type]  # a Frame's fields
            row(step.row)
            frames += 1
            evs = controller.events()
            if len(evs) > n_events:
                for ev in evs[n_events:]:
                    w = ev.get("wire")
                    wname = wires[w] if isinstance(w, int) else str(w or "")
                    writer.event(ev["t_s"], wname, ev["kind"], str(ev.get("detail", "")))
                n_events = len(evs)
            # the duties reach the board when the frame's line has been sent: with the
            # next tick's call, unless the probe reads the plant's truth in between
            out = step.output
            states = out.states
            want = probe.wants_truth(states, t_s)
            duties = list(step.duties) + pad if pad else step.duties
            if want:
                board.command(duties)
            else:
                pending = duties
            # else on_frame has nothing to do: no hold followed, or the states of the frame
            # it last looked at (it returns at once for those)
            if want or (probe.open and states is not seen):
                snap.states, snap.t_s = states, t_s
                probe.on_frame(snap, want)
                seen = states
            if t_s >= duration:
                status, reason = "success", f"completed {duration:g} s"
                break
            if out.done:
                status = "failed" if out.state in FAILED_STATES else "success"
                reason = f"controller finished ({out.state})"
                break
    except InterlockTripped as exc:
        interlock = str(exc).split(":")[0]
        writer.event(t_s, "", "interlock", str(exc))
        status, reason = "failed", str(exc)
    if pending is not None:
        board.command(pending)
    board.sync()
    dev._run_plant(dev.now_us)
    dev.duties = [0] * n_dev
    writer.event(t_s, "", "safe_stop", "heaters off (fast path: duties zeroed in process)")
    probe.on_end({})
    summary = writer.close({
        "status": status, "reason": reason, "degraded": False, "degraded_reasons": [],
        "interlock": interlock, "frames": frames, "bad_frames": 0,
        "duration_s": round(t_s, 3), "wall_s": round(time.monotonic() - t0, 3),
        "duties_zeroed": True, "watchdog_trips": 0, "no_watchdog": False,
        "heat_budget": {} if proc.heat is None else proc.heat.summary(), "run_dir": str(run_dir), "fast_path": True,
    })  # fmt: skip
    run = read_run(run_dir) if record else writer.run_data(dict(summary))
    return SimOutcome(run, dict(summary), url, probe.truth())
