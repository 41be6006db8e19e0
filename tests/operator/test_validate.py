"""smarig validate rejects what smarig run would reject, naming file and key."""

from __future__ import annotations

from pathlib import Path

import yaml

from _shared import BINARY, ROOT
from smarig.cli import main

PRFC = str(ROOT / "configs" / "prfc.yaml")


def _validate(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(["validate", *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_unknown_preset_names_file_key_and_the_near_miss(capsys, tmp_path):
    rc, _, err = _validate(capsys, BINARY, "--set", "rig.wires[0].preset=sma9")
    assert rc == 2
    assert f"{BINARY}: rig.wires[0].preset: unknown preset 'sma9' (did you mean 'sma2'?)" in err
    assert "known: sma1, sma2, ch6" in err
    # and run rejects it the same way before it opens anything: no run directory
    out = tmp_path / "r"
    assert (
        main(
            [
                "run",
                "binary",
                "--port",
                "sim://",
                "--recipe",
                BINARY,
                "--out",
                str(out),
                "--set",
                "rig.wires[0].preset=sma9",
            ]
        )
        == 2
    )
    assert not out.exists()


def test_binary_heating_reaching_the_interlock_is_rejected(capsys):
    rc, _, err = _validate(capsys, BINARY, "--set", "controller.heat_s=20")
    assert rc == 2
    assert (
        "controller.heat_s: 20 s at 5 V reaches the interlock interlocks.max_full_power_s "
        "(15 s)" in err
    )
    # below full power the interlock does not count: allowed
    assert (
        _validate(capsys, BINARY, "--set", "controller.heat_s=20", "--set", "controller.volts=3")[0]
        == 0
    )


def test_duration_checks(capsys):
    for bad in ("0", "-5"):
        rc, _, err = _validate(capsys, BINARY, "--duration", bad)
        assert rc == 2 and "--duration: expected a positive number of seconds" in err
    rc, out, _ = _validate(capsys, BINARY, "--duration", "3")
    assert rc == 0
    assert "warning: duration_s: the run ends at 3 s, before its heating starts at 5 s" in out


def test_run_rejects_a_non_positive_duration_and_warns_before_heating(capsys, tmp_path):
    assert (
        main(
            [
                "run",
                "binary",
                "--port",
                "sim://",
                "--recipe",
                BINARY,
                "--out",
                str(tmp_path / "a"),
                "--duration",
                "-5",
                "--quiet",
            ]
        )
        == 2
    )
    assert not (tmp_path / "a").exists()
    capsys.readouterr()
    assert (
        main(
            [
                "run",
                "binary",
                "--port",
                "sim://",
                "--recipe",
                BINARY,
                "--out",
                str(tmp_path / "b"),
                "--duration",
                "3",
                "--quiet",
            ]
        )
        == 0
    )
    assert "before its heating starts at 5 s: nothing will be heated" in capsys.readouterr().err


def test_run_yaml_keeps_the_effective_duration(tmp_path):
    out = tmp_path / "r"
    assert (
        main(
            [
                "run",
                "binary",
                "--port",
                "sim://",
                "--recipe",
                BINARY,
                "--out",
                str(out),
                "--duration",
                "12",
                "--quiet",
            ]
        )
        == 0
    )
    meta = yaml.safe_load((out / "run.yaml").read_text())
    assert meta["recipe"]["duration_s"] == 12


def test_print_gives_the_effective_recipe(capsys):
    rc, out, err = _validate(
        capsys, PRFC, "--print", "--duration", "100", "--set", "controller.cycles=2"
    )
    assert rc == 0 and err.startswith("ok: ")
    doc = yaml.safe_load(out)
    assert doc["duration_s"] == 100 and doc["controller"]["cycles"] == 2
    # the include is merged in: the phase resistances the run would use
    assert doc["controller"]["phase_resistances"]["sma1"]["r_ms_ohm"] > 1.0
    assert "include" not in doc


def test_key_typo_gets_did_you_mean(capsys):
    rc, _, err = _validate(capsys, BINARY, "--set", "controller.heat_sec=4")
    assert (
        rc == 2 and "controller.heat_sec (from --set): unknown key (did you mean 'heat_s'?)" in err
    )
    rc, _, err = _validate(capsys, PRFC, "--set", "controller.heating.volt=4")
    assert "controller.heating.volt (from --set): unknown key (did you mean 'volts'?)" in err
    rc, _, err = _validate(capsys, BINARY, "--set", "rig.sample_rate=20")
    assert "rig.sample_rate (from --set): unknown key (did you mean 'sample_rate_hz'?)" in err
    rc, _, err = _validate(capsys, BINARY, "--set", "controller.zzz=1")
    assert "unknown key, got 1" in err  # nothing close: no suggestion


def test_prfc_hold_keys_in_a_prdfc_recipe_are_refused_by_name(capsys):
    # PRDFC's hold has no warm start or update period: the keys did nothing there, so a
    # recipe that sets them is refused and told what PRDFC has instead
    step = str(ROOT / "configs" / "prdfc_step.yaml")
    rc, _, err = _validate(capsys, step, "--set", "controller.hold.warm_start=true")
    assert rc == 2 and "controller.hold.warm_start is a PRFC key that PRDFC does not use" in err
    assert "controller.hold_warm_start" in err
    rc, _, err = _validate(capsys, step, "--set", "controller.hold.update_s=1")
    assert rc == 2 and "controller.hold.update_s is a PRFC key" in err
    rc, _, err = _validate(capsys, PRFC, "--set", "controller.hold.update_s=1")
    assert rc == 0, err  # PRFC's own keys


def test_set_has_help_text(capsys):
    import pytest

    with pytest.raises(SystemExit):
        main(["validate", "--help"])
    out = capsys.readouterr().out
    assert "override a recipe key" in out and "--print" in out and "--duration" in out


def test_fragment_is_not_a_recipe_and_recipes_live_at_the_top():
    assert not list((ROOT / "configs").glob("phase_resistances.yaml"))
    assert (ROOT / "configs" / "rigs" / "phase_resistances.yaml").is_file()


def test_validating_a_fragment_says_it_is_one(capsys):
    frag = str(ROOT / "configs" / "rigs" / "phase_resistances.yaml")
    rc, _, err = _validate(capsys, frag)
    assert rc == 2 and "looks like a fragment that recipes include" in err


def test_keys_named_like_a_union_tag_keep_their_place_in_the_error(capsys, tmp_path):
    """pydantic puts a tagged union's tag (a profile segment's ``ramp``) in an error's
    location; only that tag is dropped, not a key of the same name elsewhere."""
    # PRFC's own ``controller.hold`` section: the path and the near miss are the hold's
    rc, _, err = _validate(capsys, PRFC, "--set", "controller.hold.keep_facto=1.0")
    assert rc == 2
    assert (
        "controller.hold.keep_facto (from --set): unknown key (did you mean 'keep_factor'?)"
        in err
    )
    # an unknown top-level key that is also a segment kind: named, no traceback
    for arg, key in (("ramp.x=1", "ramp"), ("hold=3", "hold")):
        rc, out, err = _validate(capsys, PRFC, "--set", arg)
        assert rc == 2 and "Traceback" not in out + err
        assert f"{PRFC}: {key} (from --set): unknown key" in err
    bad = tmp_path / "bad.yaml"
    doc = yaml.safe_load((ROOT / "configs" / "binary.yaml").read_text())
    doc["square"] = {"low_mm": 0}
    bad.write_text(yaml.safe_dump(doc))
    rc, _, err = _validate(capsys, str(bad))
    assert rc == 2 and f"{bad}: square: unknown key" in err and "(from --set)" not in err
    # inside a segment, the key is looked up among that segment kind's own keys
    ch6 = str(ROOT / "configs" / "profile_ch6.yaml")
    rc, _, err = _validate(capsys, ch6, "--set", "controller.segments[0].slope=1")
    assert rc == 2
    assert (
        "controller.segments[0].slope (from --set): unknown key (did you mean 'slope_per_s'?)"
        in err
    )


def test_a_set_that_cannot_be_placed_names_the_recipe_the_key_and_what_is_there(capsys):
    rc, _, err = _validate(capsys, BINARY, "--set", "controller.heat_s.zz=1")
    assert rc == 2
    assert (
        f"{BINARY}: --set controller.heat_s.zz: controller.heat_s is 5, not a mapping: "
        "it has no key 'zz'" in err
    )
    rc, _, err = _validate(capsys, BINARY, "--set", "rig.wires[5].preset=sma1")
    assert f"{BINARY}: --set rig.wires[5].preset: index [5] out of range (rig.wires has 1 entry)" in err
    rc, _, err = _validate(capsys, BINARY, "--set", "controller.heat_s[0]=1")
    assert f"{BINARY}: --set controller.heat_s[0]: controller.heat_s is 5, not a list" in err
    rc, _, err = _validate(capsys, BINARY, "--set", "mode=[1, 2]")
    assert rc == 2 and f"{BINARY}: mode (from --set): expected a mode name such as prfc" in err
    rc, _, err = _validate(capsys, str(ROOT / "configs" / "prdfc_step.yaml"), "--set", "rig.wires=0")
    assert rc == 2 and "rig.wires (from --set): input should be a valid list, got 0" in err


def test_an_unknown_mode_is_named_with_the_known_ones(capsys):
    rc, _, err = _validate(capsys, BINARY, "--set", "mode=nope")
    assert rc == 2
    assert f"{BINARY}: mode (from --set): unknown mode 'nope' (known: binary, displacement" in err
    rc, _, err = _validate(capsys, BINARY, "--mode", "nope")
    assert rc == 2 and f"{BINARY}: mode (the command's): unknown mode 'nope'" in err


def test_a_preset_file_with_bad_content_is_named_and_never_ok(capsys, tmp_path):
    bad = tmp_path / "wire.yaml"
    bad.write_text("base: sma1\nas_c: warm\n")
    rc, out, err = _validate(capsys, BINARY, "--set", f"rig.wires[0].preset=file:{bad}")
    assert rc == 2 and "ok:" not in out + err
    assert f"{BINARY}: rig.wires[0].preset: {bad}: as_c: expected a number, got 'warm'" in err


def test_a_key_given_twice_is_refused_with_both_lines(capsys, tmp_path):
    """YAML keeps the last of two equal keys silently: heat_s 5 left above a new heat_s 7
    would run 7 and validate ok. Refused, with the line of each, in a recipe, in a file it
    includes, in a preset file it names (tests/test_yamlkeys.py: merge keys)."""
    text = Path(BINARY).read_text(encoding="utf-8")
    assert "  heat_s: 5\n" in text
    rec = tmp_path / "dup.yaml"
    rec.write_text(text.replace("  heat_s: 5\n", "  heat_s: 5\n  volts: 5.0\n  heat_s: 7\n"),
                   encoding="utf-8")
    first = text.splitlines().index("  heat_s: 5") + 1
    rc, out, err = _validate(capsys, str(rec))
    assert rc == 2 and "ok:" not in out + err
    assert f"{rec}:{first + 2}:3:" in err and "'heat_s' given twice" in err
    assert f"first at line {first}" in err

    frag = tmp_path / "rig.yaml"
    frag.write_text("rig:\n  ambient_c: 24\n  ambient_c: 30\n", encoding="utf-8")
    inc = tmp_path / "inc.yaml"
    inc.write_text(f"include: {frag.name}\n" + text, encoding="utf-8")
    rc, out, err = _validate(capsys, str(inc))
    assert rc == 2 and f"{frag}:3:3:" in err and "'ambient_c' given twice" in err

    wire = tmp_path / "wire.yaml"
    wire.write_text("base: sma1\nh0_w_m2k: 40\nas_c: 60\nh0_w_m2k: 45\n", encoding="utf-8")
    rc, out, err = _validate(capsys, BINARY, "--set", f"rig.wires[0].preset=file:{wire}")
    assert rc == 2 and f"{wire}:4:1: not valid YAML: key 'h0_w_m2k' given twice" in err
