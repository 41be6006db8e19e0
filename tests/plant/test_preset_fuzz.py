"""Every WireParams field of a preset file, set to a value of the wrong kind or far out of
range, is either refused with a PlantError naming the file or builds a rig whose state stays
finite: a fitted or hand-edited wire never runs silently into nan.

Found this way (and fixed): ``.nan``/``.inf`` were accepted in most fields, and constants far
outside a wire's (a crimp of 1e-12 J/K, h0 of 1e9) made the explicit step blow up.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smarig.errors import PlantError
from smarig.plant import PRESETS, RIG_PRESETS, Rig, WireParams, load_preset_file

VALUES = ("x", "[1, 2]", "{a: 1}", "null", ".nan", ".inf", "-1", "0", "1e9", "true", "[]", "1e-12")
FIELDS = [f.name for f in dataclasses.fields(WireParams)]


@pytest.mark.parametrize("base", ["sma1", "sma1_nodes"])
def test_every_field_bad_or_extreme_is_refused_or_stays_finite(tmp_path, base):
    path = tmp_path / "w.yaml"
    unclear = []
    for field in FIELDS:
        for value in VALUES:
            path.write_text(f"base: {base}\n{field}: {value}\n")
            try:
                w = load_preset_file(path)
            except PlantError as exc:
                if "w.yaml" not in str(exc):
                    unclear.append((field, value, f"no file in: {exc}"))
                continue
            except Exception as exc:  # noqa: BLE001 - what the test looks for
                unclear.append((field, value, repr(exc)))
                continue
            try:
                rig = Rig([w, PRESETS["sma2"]], RIG_PRESETS["sma1"], seed=0)
                rig.step(1.0, [1.0, 0.0])
                rig.step(5.0, [0.0, 0.0])
            except PlantError:
                continue
            except Exception as exc:  # noqa: BLE001
                unclear.append((field, value, repr(exc)))
                continue
            if not (np.all(np.isfinite(rig._OUT)) and np.all(np.isfinite(rig._S[:, :, 0]))):
                unclear.append((field, value, "non-finite state"))
    assert not unclear, unclear[:5]
