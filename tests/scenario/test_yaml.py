"""The scenario YAML reader: libyaml, the JSON fast path for number lists, aliases.

The oracle is PyYAML's pure-Python ``SafeLoader`` with the same YAML 1.2 float resolver
(the reader before issue 14): every document must give the same Python values.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from persimon.errors import ScenarioError
from persimon.scenario import _yaml
from persimon.scenario._load import parse_scenario_text


class _Pure(yaml.SafeLoader):  # type: ignore[misc]
    construct_mapping = _yaml._Loader.construct_mapping


_Pure.yaml_implicit_resolvers = _yaml._Loader.yaml_implicit_resolvers


def _oracle(text: str) -> object:
    return yaml.load(text, Loader=_Pure)


def _numbers(n: int) -> list[list[float | int]]:
    rng = np.random.default_rng(3)
    out: list[list[float | int]] = []
    for k in range(n):
        # ints, plain decimals, exponents with and without a dot and sign, negatives, -0
        x = [int(rng.integers(-50, 50)), float(np.round(rng.normal(), 6)), 1e-3 * k, -0.0,
             float(f"{rng.uniform(1, 9):.3f}e{int(rng.integers(-5, 5))}")]
        out.append([x[k % 5], x[(k + 2) % 5]])
    return out


def test_libyaml_is_used_when_pyyaml_has_it() -> None:
    if hasattr(yaml, "CSafeLoader"):
        assert issubclass(_yaml._Loader, yaml.CSafeLoader)


def test_long_number_lists_give_the_oracle_values() -> None:
    pts = _numbers(600)
    text = "points:\n  xy: " + json.dumps(pts).replace("e-0", "e-") + "\n  production: 1e3\n"
    assert len(_yaml._json_spans(text)) == 1  # the fast path is taken
    got = parse_scenario_text(text, "yaml", "x.yaml")
    assert got == _oracle(text)
    assert got["points"]["production"] == 1000.0  # YAML 1.2 float without a dot


@pytest.mark.parametrize("odd", ["010", ".5", "1_000", "+1", "0x1F", "1e400"])
def test_yaml_only_number_forms_fall_back_to_yaml(odd: str) -> None:
    # JSON refuses these (or, for 1e400, gives inf as YAML does); values must not change.
    body = ", ".join(["[1.5, 2]"] * 400 + [f"[{odd}, 1]"])
    text = f"xy: [{body}]\n"
    assert parse_scenario_text(text, "yaml", "x.yaml") == _oracle(text)


def test_line_numbers_after_a_long_list_are_kept() -> None:
    pts = json.dumps(_numbers(600), indent=1)  # the list spans many lines
    text = f"points:\n  xy: {pts}\n  production: 0.1\n  production: 0.2\n"
    line = text.splitlines().index("  production: 0.2") + 1
    with pytest.raises(ScenarioError, match=rf"line {line}, column 3: found duplicate key"):
        parse_scenario_text(text, "yaml", "x.yaml")


def test_a_number_list_inside_a_string_stays_a_string() -> None:
    inner = json.dumps(_numbers(300))
    text = f'note: "list\n{inner}"\nother: 1\n'
    got = parse_scenario_text(text, "yaml", "x.yaml")
    assert got == _oracle(text)
    assert isinstance(got["note"], str)


def test_the_placeholder_tag_cannot_be_forged() -> None:
    with pytest.raises(ScenarioError, match="could not determine a constructor"):
        parse_scenario_text("a: !persimon-json-0000 0\n", "yaml", "x.yaml")


def test_aliases_within_the_limit_load_and_a_bomb_does_not() -> None:
    ok = "base: &b {min: 0.1, max: 1.0}\nr1: *b\nr2: *b\n"
    assert parse_scenario_text(ok, "yaml", "x.yaml") == _oracle(ok)
    lines = ['l0: &l0 ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    lines += [f"l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * 9)}]" for k in range(1, 8)]
    # 9^8 = 4.3e7 nodes from 72 written ones
    with pytest.raises(ScenarioError, match=r"x.yaml: refused YAML: aliases expand"):
        parse_scenario_text("\n".join(lines) + "\n", "yaml", "x.yaml")


# ------------------------------------------------- block sequences of flat number lists


def _block(pts: list[list[float | int]], indent: str = "  ") -> str:
    # What yaml.safe_dump(default_flow_style=None) writes: one "- [x, y]" line per entry.
    return "".join(f"{indent}- {json.dumps(p).replace('e-0', 'e-')}\n" for p in pts)


def _same(text: str) -> object:
    got = parse_scenario_text(text, "yaml", "x.yaml")
    # repr, not ==: 1 == 1.0 and 0.0 == -0.0, but an int or a sign must not change either.
    assert repr(got) == repr(_oracle(text))
    return got


def test_a_block_list_of_pairs_gives_the_oracle_values() -> None:
    pts = _numbers(600)
    text = "points:\n  xy:\n" + _block(pts) + "  production: 1e3\nrobots: []\n"
    assert [lead for *_, lead in _yaml._json_spans(text)] == [" "]  # the block path is taken
    got = _same(text)
    assert isinstance(got, dict)
    assert got["points"]["xy"] == pts


def test_yaml_safe_dump_output_takes_the_block_path_and_keeps_the_values() -> None:
    pts = _numbers(300)
    doc = {"points": {"xy": pts, "production": [0.5] * 300},
           "robots": [{"name": "r0", "path": {"circle": {"center": [0, 0], "radius": 3.0}}}]}
    text = yaml.safe_dump(doc, default_flow_style=None, sort_keys=False)
    assert "  - [" in text
    assert any(lead == " " for *_, lead in _yaml._json_spans(text))
    assert _same(text) == doc


@pytest.mark.parametrize("indent", ["  ", "    "])
def test_a_block_list_at_the_top_level_or_indented_deeper_than_its_key(indent: str) -> None:
    _same("xy:\n" + _block(_numbers(100), indent) + "other: 1\n")
    _same("a:\n  xy:\n" + _block(_numbers(100), "  " + indent) + "b: 2\n")  # at file end too
    _same("xy:\n" + _block(_numbers(100), indent).rstrip("\n"))


@pytest.mark.parametrize("odd", ["010", ".5", "1_000", "+1", "0x1F", "1e400", "1.", "-0"])
def test_yaml_only_forms_in_a_block_list_fall_back_to_yaml(odd: str) -> None:
    text = "xy:\n" + _block([[1.5, 2]] * 100, "") + f"- [{odd}, 1]\n" + _block([[3, 4]] * 100, "")
    _same(text)


@pytest.mark.parametrize("tail", [
    "- other\n",               # the same sequence goes on with another kind of entry
    "- [1, [2]]\n",            # a nested list: not flat
    "  - [1, 2]\n",            # deeper: a YAML error either way
    "  more: 1\n",             # deeper than the key: a YAML error either way
    "- [1, 2,]\n",             # trailing comma: YAML's, not JSON's
    "- [1, 2] # a comment\n",  # YAML comment after an entry
])
def test_a_block_list_that_does_not_end_cleanly_is_read_by_yaml(tail: str) -> None:
    text = "xy:\n" + _block(_numbers(100), "") + tail + "b: 1\n"
    try:
        want = repr(_oracle(text))
    except yaml.YAMLError:
        with pytest.raises(ScenarioError):
            parse_scenario_text(text, "yaml", "x.yaml")
        return
    assert repr(parse_scenario_text(text, "yaml", "x.yaml")) == want


def test_comments_and_blank_lines_after_a_block_list() -> None:
    _same("a:\n  xy:\n" + _block(_numbers(100)) + "\n      # note\n\n  b: 1\n")


def test_a_block_list_inside_a_literal_string_stays_text() -> None:
    text = "note: |\n  xy:\n" + _block(_numbers(100), "  ") + "other: 1\n"
    got = _same(text)
    assert isinstance(got, dict)
    assert isinstance(got["note"], str)


def test_line_numbers_after_a_block_list_are_kept() -> None:
    text = "points:\n  xy:\n" + _block(_numbers(200)) + "  production: 0.1\n  production: 0.2\n"
    assert _yaml._json_spans(text)
    line = text.splitlines().index("  production: 0.2") + 1
    with pytest.raises(ScenarioError, match=rf"line {line}, column 3: found duplicate key"):
        parse_scenario_text(text, "yaml", "x.yaml")


def test_a_duplicate_block_list_key_is_still_refused() -> None:
    text = "points:\n  xy:\n" + _block(_numbers(100)) + "  xy:\n" + _block(_numbers(100))
    line = 2 + 100 + 1
    with pytest.raises(ScenarioError, match=rf"line {line}, column 3: found duplicate key"):
        parse_scenario_text(text, "yaml", "x.yaml")
