"""The per-frame processor (smarig.runner.frame) against recorded runs.

Each recorded row holds the raw frame (seq, device clock, flags, tap counts,
applied duties, laser and load counts), so the frames of a run can be fed again
to a fresh :class:`FrameProcessor` built from the recipe as run, and every
derived column (volts, resistances, filtered resistance, commanded duty, states,
references, displacement, force) must come out as recorded.

- tests/data/base_runs/: PRFC and PRDFC runs recorded by smarig before the
  processor existed (commit 7940fb0, the run loop's own per-frame code): the
  processor reproduces the old loop's rows.
- a run recorded now by :class:`smarig.runner.Runner` on sim://: the loop adds
  nothing to the processor's rows (compared as text, byte for byte).
"""

from __future__ import annotations

import copy
import csv
import gzip
import io
import math

import pytest
import yaml

from _shared import ROOT
from smarig.recipe import load_recipe
from smarig.record.writer import csv_line, frame_columns
from smarig.runner import Runner
from smarig.runner.frame import FrameProcessor
from smarig.types import Flags, Frame

BASE_RUNS = ROOT / "tests/data/base_runs"


def _frames(header: list[str], rows: list[list[str]], wires: list[str]):
    """The raw frames and device times of recorded rows."""
    col = {name: i for i, name in enumerate(header)}
    for r in rows:
        taps = tuple(tuple(int(r[col[f"{w}_c{j}"]]) for j in (1, 2, 3)) for w in wires)
        duties = tuple(int(r[col[f"{w}_duty"]]) for w in wires)
        yield float(r[col["t_s"]]), Frame(
            seq=int(r[col["seq"]]), t_ms=int(r[col["device_ms"]]), flags=Flags(int(r[col["flags"]])),
            taps=taps, disp=int(r[col["disp_counts"]]), load=int(r[col["load_counts"]]), duties=duties,
        )  # fmt: skip


def _replay(processor: FrameProcessor, header, rows, wires) -> list[str]:
    return [csv_line(processor.step(f, t).row) for t, f in _frames(header, rows, wires)]


def _base_run(mode: str):
    d = BASE_RUNS / mode
    meta = yaml.safe_load((d / "run.yaml").read_text(encoding="utf-8"))
    with gzip.open(d / "frames.csv.gz", "rt", encoding="utf-8", newline="") as f:
        text = f.read()
    lines = text.splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    rows = list(csv.reader(io.StringIO("".join(lines[1:]))))
    loaded = load_recipe(None, data=meta["recipe"])
    return loaded, meta, header, rows, lines[1:]


def _same_cell(a: str, b: str) -> bool:
    if a == b:
        return True
    try:
        x, y = float(a), float(b)
    except ValueError:
        return False
    # 6 significant digits are recorded; the filter's coefficients (scipy) may differ in
    # the last bit on another machine, which can move the 6th digit
    return math.isclose(x, y, rel_tol=2e-6, abs_tol=1e-12)


@pytest.mark.parametrize("mode", ["prfc", "prdfc"])
def test_processor_reproduces_the_old_loops_rows(mode):
    loaded, meta, header, rows, lines = _base_run(mode)
    wires = list(meta["wires"])
    assert header == frame_columns(wires)
    processor = FrameProcessor.from_recipe(loaded, duration_s=meta["duration_s"])
    got = _replay(processor, header, rows, wires)
    bad = []
    for i, (new, old) in enumerate(zip(got, rows, strict=True)):
        cells = new.rstrip("\n").split(",")
        diff = [header[j] for j, (a, b) in enumerate(zip(cells, old, strict=True))
                if not _same_cell(a, b)]  # fmt: skip
        if diff:
            bad.append((i, diff))
    assert not bad, f"{len(bad)} of {len(rows)} rows differ; first: row {bad[0][0]}: {bad[0][1]}"
    # the run did something worth comparing: heating, holding, references
    states = {r[header.index(f"{w}_state")] for r in rows for w in wires}
    duty = [int(r[header.index(f"{wires[0]}_duty_cmd")]) for r in rows]
    assert len(states) >= 2 and max(duty) > 0 and min(duty) == 0


def test_replay_sees_a_changed_calibration():
    """The comparison above is sensitive: a 1 % larger shunt changes every resistance."""
    _, meta, header, rows, _ = _base_run("prfc")
    wires = list(meta["wires"])
    data = copy.deepcopy(meta["recipe"])
    for w in data["rig"]["wires"]:
        w["r_shunt_ohm"] = 1.01 * w.get("r_shunt_ohm", 1.1)
    p = FrameProcessor.from_recipe(load_recipe(None, data=data), duration_s=meta["duration_s"])
    got = _replay(p, header, rows[:50], wires)
    col = header.index(f"{wires[0]}_r_raw_ohm")
    changed = [not _same_cell(g.split(",")[col], r[col]) for g, r in zip(got, rows, strict=False)]
    assert sum(changed) > 40


def test_runner_rows_are_the_processors(tmp_path):
    """A run recorded now: the loop writes exactly the processor's rows."""
    recipe = ROOT / "configs/binary.yaml"
    out = tmp_path / "run"
    res = Runner(load_recipe(recipe), "sim://?seed=7", out, duration_s=20.0).run()
    assert res.status == "success"
    lines = (out / "frames.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    rows = list(csv.reader(io.StringIO("".join(lines[1:]))))
    assert len(rows) == 401
    wires = ["sma1"]
    got = _replay(FrameProcessor.from_recipe(load_recipe(recipe), duration_s=20.0), header, rows, wires)
    assert got == lines[1:]


def test_quick_init_builds_what_the_dataclass_init_builds():
    """The per-frame types' faster __init__ (smarig.types.quick_init): the same arguments,
    defaults and errors as the dataclass's own, and the instances stay frozen."""
    import dataclasses

    import pytest

    from smarig.control import Output, Sample
    from smarig.runner.frame import Step
    from smarig.types import quick_init

    @dataclasses.dataclass(frozen=True, slots=True)
    class Plain:
        a: int
        b: tuple = ()
        c: float | None = None

    Quick = quick_init(dataclasses.dataclass(frozen=True, slots=True)(
        type("Quick", (), {"__annotations__": dict(Plain.__annotations__), "b": (), "c": None})))
    for args, kw in (((1,), {}), ((1, (2,)), {}), ((1,), {"c": 0.5}), ((), {"a": 3, "b": (4,)})):
        p, q = Plain(*args, **kw), Quick(*args, **kw)
        assert (p.a, p.b, p.c) == (q.a, q.b, q.c)
    for args, kw in (((), {}), ((1, 2, 3, 4), {}), ((1,), {"d": 1}), ((1,), {"a": 2})):
        with pytest.raises(TypeError):
            Plain(*args, **kw)
        with pytest.raises(TypeError):
            Quick(*args, **kw)
    o = Output((1, 2), ("a", "b"), "x", done=True)
    assert (o.r_ref_ohm, o.ref_mm, o.done, o.extra) == ((), None, True, ())
    s = Sample(1.0, (2.0,), (3.0,), 0.1, 0.2, (0,))
    for obj in (o, s, Step(s, o, (0,), [])):
        with pytest.raises(dataclasses.FrozenInstanceError):
            obj.__setattr__(dataclasses.fields(obj)[0].name, None)
    assert dataclasses.replace(o, state="y").state == "y"
    with pytest.raises(TypeError, match="default_factory"):
        quick_init(dataclasses.dataclass(frozen=True, slots=True)(type("F", (), {
            "__annotations__": {"a": list}, "a": dataclasses.field(default_factory=list)})))


def test_fast_new_builds_what_the_class_builds():
    """smarig.types.fast_new: the per-frame types built by the faster constructor are
    instances of their class, equal to (and hashing as) the class's own, still frozen,
    with the same arguments, defaults and errors; a class it cannot build is returned."""
    import copy
    import dataclasses
    import pickle

    import pytest

    from smarig.control import Output, Sample
    from smarig.runner.frame import Step
    from smarig.types import fast_new

    new_output, new_sample, new_step = fast_new(Output), fast_new(Sample), fast_new(Step)
    assert new_output is not Output and new_sample is not Sample and new_step is not Step
    for args, kw in ((((1, 2), ("a", "b"), "x"), {}), (((1,), ("a",), "x", (0.5,), 1.0, True),
                                                         {}), (((0,), ("h",), "y"), {"done": True})):
        o, q = Output(*args, **kw), new_output(*args, **kw)
        assert type(q) is Output and q == o and hash(q) == hash(o) and repr(q) == repr(o)
        assert pickle.loads(pickle.dumps(q)) == o and copy.copy(q) == o
    s = new_sample(1.0, (2.0,), (3.0,), 0.1, 0.2, (0,))
    assert s == Sample(1.0, (2.0,), (3.0,), 0.1, 0.2, (0,))
    st = new_step(s, o, (0,), [1])
    assert type(st) is Step and st == Step(s, o, (0,), [1])
    for obj in (q, s, st):
        with pytest.raises(dataclasses.FrozenInstanceError):
            obj.__setattr__(dataclasses.fields(obj)[0].name, None)
    for args, kw in (((), {}), ((1, 2, 3, 4, 5, 6, 7, 8), {}), (((1,), ("a",), "x"), {"d": 1})):
        with pytest.raises(TypeError):
            new_output(*args, **kw)

    @dataclasses.dataclass(frozen=True)  # no slots: nothing to build faster
    class NoSlots:
        a: int

    assert fast_new(NoSlots) is NoSlots
