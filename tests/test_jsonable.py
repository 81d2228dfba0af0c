"""to_jsonable (persimon._io): its fast paths give what the plain recursion gives."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from persimon._io import to_jsonable


def _oracle(obj: Any) -> Any:
    # The definition, one isinstance test per object (the code before its fast paths).
    if isinstance(obj, dict):
        return {str(k): _oracle(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_oracle(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _oracle(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def test_fast_paths_match_the_recursion_types_included() -> None:
    doc = {
        "floats": np.array([0.5, -0.0, 1e300, 5e-324]),
        "f32": np.array([[0.1, 2.0]], dtype=np.float32),
        "nonfinite": np.array([1.0, np.nan, np.inf]),  # not the fast path: None for each
        "ints": np.arange(4, dtype=np.int32), "uints": np.array([2**63], dtype=np.uint64),
        "bools": np.array([True, False]), "zero_d": np.array(2.5),
        "strings": np.array(["a", "b"]),
        "plain": [1, "a", True, None], "pyfloats": [0.5, 1e-9],
        "pynan": [0.5, float("nan")], "mixed": [1, 2.5, np.float64(3.0), (4, 5)],
        1: {"nested": [[1.0, 2.0], [float("inf")]]},
    }
    got = to_jsonable(doc)
    assert repr(got) == repr(_oracle(doc))
    assert got["nonfinite"] == [1.0, None, None]
    assert got["pynan"] == [0.5, None]
    assert type(got["floats"][0]) is float
    assert type(got["uints"][0]) is int
    plain = doc["plain"]
    assert isinstance(plain, list)
    assert got["plain"] is not plain  # a copy, as the recursion makes


# --- dumps_indented: json.dumps(indent=...) with lists of numbers on one line ---------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from persimon._io import dumps_indented  # noqa: E402

_SCALAR = (st.none() | st.booleans() | st.integers(-10**20, 10**20)
           | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=5))
_JSON = st.recursive(_SCALAR, lambda inner: st.lists(inner, max_size=4)
                     | st.dictionaries(st.text(max_size=4), inner, max_size=4), max_leaves=30)


def _number_lists_joined(text: str) -> str:
    # json.dumps(indent=1) writes one number per line; join every list of numbers.
    import json

    def walk(v: Any, depth: int) -> str:
        pad, inner = " " * depth, " " * (depth + 1)
        if isinstance(v, dict):
            if not v:
                return "{}"
            return "{\n" + ",\n".join(f"{inner}{json.dumps(k)}: {walk(x, depth + 1)}"
                                      for k, x in v.items()) + f"\n{pad}}}"
        if isinstance(v, list) and v and not all(
                x is None or type(x) in (int, float, bool) for x in v):
            return "[\n" + ",\n".join(inner + walk(x, depth + 1) for x in v) + f"\n{pad}]"
        return json.dumps(v)

    return walk(json.loads(text), 0)


@settings(max_examples=200, deadline=None)
@given(_JSON)
def test_dumps_indented_is_json_dumps_with_number_lists_on_one_line(doc: Any) -> None:
    import json

    text = dumps_indented(doc)
    assert json.loads(text) == doc
    # The layout: what json.dumps(indent=1) writes, once its number lists are joined (an
    # independent re-rendering of the same value, not the function under test).
    assert text == _number_lists_joined(json.dumps(doc, indent=1))
    if not any(isinstance(v, list) for v in _leaves_and_lists(doc)):
        assert text == json.dumps(doc, indent=1)  # no list at all: exactly json's text


def _leaves_and_lists(v: Any) -> list[Any]:
    if isinstance(v, dict):
        return [x for item in v.values() for x in [item, *_leaves_and_lists(item)]]
    if isinstance(v, list):
        return [v, *(x for item in v for x in _leaves_and_lists(item))]
    return []


def test_dumps_indented_refuses_nan_like_json() -> None:
    import pytest

    with pytest.raises(ValueError, match="JSON compliant"):
        dumps_indented({"a": [1.0, float("nan")]})
