"""smarig.sim.url.parse_query: the shared grammar of simulated-rig URLs."""

from __future__ import annotations

import pytest

from smarig.errors import SmarigError
from smarig.sim.url import (
    Param,
    UrlError,
    boolean,
    choice,
    float_range,
    int_range,
    name_list,
    optional,
    parse_query,
)

ACC = {
    "wires": Param(name_list, ("sma1", "sma2"), "<names, comma separated>"),
    "ambient": Param(optional(float_range(-40, 150)), None, "<°C>"),
    "seed": Param(int_range(0, 10), 0, "<0..10>"),
    "noise": Param(boolean, True, "<0 or 1>"),
    "firmware": Param(choice(["smarig", "legacy"]), "smarig", "<smarig or legacy>"),
}


def test_defaults_and_conversion() -> None:
    assert parse_query("sim://", "sim", ACC) == {
        "wires": ("sma1", "sma2"),
        "ambient": None,
        "seed": 0,
        "noise": True,
        "firmware": "smarig",
    }
    got = parse_query("sim://?wires=ch6&ambient=22.5&seed=3&noise=0&firmware=LEGACY", "sim", ACC)
    assert got == {
        "wires": ("ch6",),
        "ambient": 22.5,
        "seed": 3,
        "noise": False,
        "firmware": "legacy",
    }
    assert parse_query("avrsim:///?seed=1", "avrsim", ACC)["seed"] == 1


@pytest.mark.parametrize(
    "url, fragment",
    [
        ("sim://?bogus=1", "unknown parameter 'bogus'"),
        ("sim://?seed=1&seed=2", "given twice"),
        ("sim://?seed=11", "expected seed=<0..10> (11 outside 0..10)"),
        ("sim://?seed=x", "not an integer"),
        ("sim://?noise=2", "not 0 or 1"),
        ("sim://?ambient=hot", "not a number"),
        ("sim://?ambient=nan", "outside"),
        ("sim://?wires=sma1,,sma2", "empty name"),
        ("sim://?firmware=avr", "not one of smarig, legacy"),
        ("sim://rig?seed=1", "unexpected 'rig'"),
        ("loop://", "not a sim:// URL"),
        ("sim://?seed", "malformed query"),
    ],
)
def test_errors_name_the_problem_and_list_every_key(url: str, fragment: str) -> None:
    with pytest.raises(UrlError) as info:
        parse_query(url, "sim", ACC)
    msg = str(info.value)
    assert fragment in msg
    assert msg.startswith(url)
    assert (
        "expected sim://[?key=value&...] with keys: wires=<names, comma separated> "
        "(default sma1,sma2), ambient=<°C> (default none), seed=<0..10> (default 0), "
        "noise=<0 or 1> (default 1), firmware=<smarig or legacy> (default smarig)" in msg
    )
    assert isinstance(info.value, SmarigError) and isinstance(info.value, ValueError)
