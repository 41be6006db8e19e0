"""Checks before any heat, from a short run with every duty 0 (pure: record in, text out).

Each check returns '' when it passes, else a one-line diagnosis naming what is
wrong and what to look at:

- firmware: a smarig firmware (not the thesis's legacy sketch, which has no
  watchdog), with its watchdog on (``watchdog_ms`` at most 1 s);
- taps: the three tap voltages of the wire in order (supply side > wire/shunt
  node > shunt/MOSFET node > 0) and not railed;
- resistance: the wire's resistance within the recipe's interlock range
  ``interlocks.r_min_ohm .. r_max_ohm`` and steady (noise under 5 mOhm RMS);
- displacement sensor and load cell: readings inside the ADC's range (not
  railed at 0 or 1023 counts: unplugged or saturated) and steady at rest; the
  load cell's at-rest reading is the zero the section records.

:func:`displacement_alive` runs on the first pulse that transformed the wire:
its resistance fell, so the displacement sensor must have moved.
"""

from __future__ import annotations

import numpy as np

from smarig.recipe import LoadedRecipe
from smarig.record import RunData

RAIL = 3  # counts from 0 or the ADC's top that count as railed


def check_rig(run: RunData, wire: str, rig: LoadedRecipe) -> str:
    """'' if ``wire`` of the rig passes the checks before heat, else the diagnosis."""
    hello = run.run_meta.hello
    if hello.get("legacy"):
        return ("firmware: the thesis's legacy sketch answers (no watchdog, no hello): "
                "flash firmware/arduino_mega (docs/firmware.md)")
    if not str(hello.get("firmware", "")).startswith("smarig"):
        return f"firmware: unknown firmware {hello.get('firmware')!r}: flash firmware/arduino_mega"
    wd = int(hello.get("watchdog_ms") or 0)
    if not 0 < wd <= 1000:
        return (f"firmware: watchdog {wd} ms (expected on, at most 1000 ms): the firmware must "
                "zero the heaters when the host stops answering")
    adc_max = rig.recipe.calibration.adc_max
    c1, c2, c3 = (run.col(f"{wire}_c{i}") for i in (1, 2, 3))
    m1, m2, m3 = (float(np.median(c)) for c in (c1, c2, c3))
    if not m1 > m2 > m3 > RAIL:
        return (f"taps: tap counts v1 {m1:.0f} > v2 {m2:.0f} > v3 {m3:.0f} > 0 expected at "
                f"rest: a tap on the wrong node or loose (docs/operating.md, wiring check)")
    r = run.wire(wire, "r_raw_ohm")
    r = r[np.isfinite(r)]
    il = rig.recipe.interlocks
    if len(r) < 10:
        return "resistance: fewer than 10 measurable readings at rest (measurement pulse off?)"
    rm = float(np.median(r))
    if not il.r_min_ohm <= rm <= il.r_max_ohm:
        return (f"resistance: {rm:.3f} ohm at rest, outside interlocks.r_min_ohm .. r_max_ohm "
                f"({il.r_min_ohm:g} .. {il.r_max_ohm:g} ohm): check r_shunt_ohm and the taps")
    sd = float(np.std(r))
    if sd > 0.005:
        return f"resistance: {1e3 * sd:.1f} mOhm RMS at rest (expected < 5): a loose tap or shunt"
    for col, what in (("disp_counts", "displacement sensor"), ("load_counts", "load cell")):
        x = run.col(col)
        med = float(np.median(x))
        if med <= RAIL or med >= adc_max - RAIL:
            return (f"{what}: reads {med:.0f} counts at rest, railed (unplugged, unpowered or "
                    "saturated): check its cable and supply")
        if float(np.ptp(x)) > 0.05 * adc_max:
            return f"{what}: moves {float(np.ptp(x)):.0f} counts at rest (expected steady)"
    return ""


def load_zero_n(run: RunData) -> float:
    """At-rest load-cell reading, N."""
    return float(np.median(run.col("force_n")))


def displacement_alive(run: RunData, wire: str, fall_ohm: float = 0.01,
                       min_mm: float = 0.02) -> str:
    """'' unless the wire's resistance fell by ``fall_ohm`` in this pulse (it transformed)
    while the displacement moved less than ``min_mm``."""
    t = run.t
    ons = [float(e["t_s"]) for e in run.events if e["wire"] == wire and e["kind"] == "heat_on"]
    if not ons:
        return ""
    r = run.wire(wire, "r_ohm")
    pre = (t < ons[0]) & np.isfinite(r)
    after = (t >= ons[0]) & np.isfinite(r)
    if not np.any(after) or not np.any(pre):
        return ""
    # the transformation takes R below the cold wire's (R_af < R_mf); heat alone raises it
    fell = float(np.median(r[pre]) - np.min(r[after]))
    d = run.col("disp_mm")
    moved = float(np.max(d[after]) - np.median(d[t < ons[0]]))
    if fell >= fall_ohm and moved < min_mm:
        return (f"displacement sensor: did not move ({moved:.3f} mm) while the wire transformed "
                f"(R fell {1e3 * fell:.0f} mOhm below the cold wire's): check the laser's aim and cable")
    return ""
