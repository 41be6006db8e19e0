"""smarig.yamlkeys: a key given twice in one mapping is refused; merges are not duplicates."""

from __future__ import annotations

import pytest
import yaml

from smarig import yamlkeys


@pytest.mark.parametrize("text, key, line, first", [
    ("a: 1\nb: 2\na: 3\n", "a", 3, 1),
    ("top:\n  x: 1\n  y: 2\n  x: 1\n", "x", 4, 2),  # the same value twice is still two keys
    ("l:\n  - {n: 1, m: 2, n: 3}\n", "n", 2, 2),
    ("a: 1\n'a': 2\n", "a", 2, 1),  # quoting does not make another key
])
def test_a_key_given_twice_names_both_lines(text, key, line, first):
    with pytest.raises(yaml.MarkedYAMLError) as e:
        yamlkeys.load(text)
    assert f"key {key!r} given twice" in e.value.problem
    assert f"first at line {first}" in e.value.problem
    assert e.value.problem_mark.line + 1 == line
    assert yamlkeys.describe(e.value, "f.yaml").startswith(f"f.yaml:{line}:")


def test_merge_keys_and_their_overrides_are_not_duplicates():
    doc = yamlkeys.load("base: &b {x: 1, y: 2}\nc:\n  <<: *b\n  x: 5\nd: *b\n")
    assert doc == {"base": {"x": 1, "y": 2}, "c": {"x": 5, "y": 2}, "d": {"x": 1, "y": 2}}


def test_keys_of_different_types_are_different_keys_and_safe_load_agrees():
    text = "1: int\n'1': str\ntrue: yes\nx: [1, 2]\n"
    assert yamlkeys.load(text) == yaml.safe_load(text)
    with pytest.raises(yaml.constructor.ConstructorError):  # still a SafeLoader
        yamlkeys.load("x: !!python/object:os.system ls\n")
