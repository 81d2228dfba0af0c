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
