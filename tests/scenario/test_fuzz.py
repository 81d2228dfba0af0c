"""Any document gives a Scenario or a one-line ScenarioError: never another exception."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from persimon.errors import ScenarioError
from persimon.scenario import scenario_from_dict

from ._helpers import MINIMAL

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-5, 5)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=5),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=3)
    ),
    max_leaves=8,
)


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


EXTENSIONS = tomllib.loads(
    (Path(__file__).resolve().parents[2] / "examples" / "extensions.toml").read_text()
)
BASES = [(MINIMAL, p) for p in _paths(MINIMAL)[1:]] + [
    (EXTENSIONS, p) for p in _paths(EXTENSIONS)[1:]
]


@given(
    st.sampled_from([MINIMAL, EXTENSIONS]),
    st.lists(st.tuples(st.sampled_from(BASES), json_values), min_size=1, max_size=3),
)
@settings(max_examples=200, deadline=None)
def test_mutated_documents_fail_cleanly(
    base: dict[str, Any], edits: list[tuple[tuple[dict[str, Any], tuple[Any, ...]], Any]]
) -> None:
    doc: Any = copy.deepcopy(base)
    edits = [((b, path), value) for (b, path), value in edits if b is base]
    for (_, path), value in edits:
        node = doc
        try:
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier edit replaced a parent
    try:
        scenario_from_dict(doc)
    except ScenarioError as e:
        text = str(e)
        assert text
        assert "\n" not in text
        assert "Input should" not in text, text
        assert "<scalar>" not in text, text
