"""avrsim:// pin maps: ``pins=thesis`` and explicit maps (no simulation needed)."""

from __future__ import annotations

import pytest

from smarig.sim.avr._lib import AvrSimError
from smarig.sim.avr.machine import MEGA_WIRES, THESIS_PINS, parse_pin_map


def test_thesis_map_is_the_sketchs_wiring():
    pm = parse_pin_map("thesis")
    assert pm is THESIS_PINS and (pm.disp, pm.load) == (15, 11)
    assert [w.pwm_pin for w in pm.wires] == [3, 4, 5]
    assert [w.taps for w in pm.wires] == [(0, 3, 6), (1, 4, 7), (2, 5, 8)]
    # pins 3 and 5 are timer 3's OC3C and OC3A, pin 4 is timer 0's OC0B
    assert [(w.tccra, w.ocr) for w in pm.wires] == [(0x90, 0x9C), (0x44, 0x48), (0x90, 0x98)]
    assert parse_pin_map("smarig").wires == MEGA_WIRES


def test_explicit_map_for_the_wire_on_sketch_channel_1():
    pm = parse_pin_map("4:1:4:7,disp:15,load:11")
    assert len(pm.wires) == 1 and pm.wires[0] == THESIS_PINS.wires[1]
    assert (pm.disp, pm.load) == (15, 11)


@pytest.mark.parametrize(
    ("text", "what"),
    [("13:0:1:2", "no PWM output"), ("3:0:1", "bad entry"), ("3:0:1:2,disp:1", "distinct"),
     ("disp:15", "no wire"), ("x", "bad entry")],
)
def test_bad_maps_are_refused_with_the_form(text, what):
    with pytest.raises(AvrSimError, match=what):
        parse_pin_map(text)
