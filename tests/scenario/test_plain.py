"""_plain (scenario/_load.py): library inputs made plain for pydantic, fast path included."""

from __future__ import annotations

from typing import Any

import numpy as np

from persimon.scenario._load import _plain


def _oracle(obj: Any) -> Any:
    # The definition, one isinstance test per object (the code before its fast path).
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {k: _oracle(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_oracle(v) for v in obj]
    return obj


def test_plain_lists_are_copied_and_numpy_anywhere_is_converted() -> None:
    xy = [[0.5, 1], [2, -0.0], [True, None], ["a", 1e300]]
    doc = {
        "xy": xy,
        "mixed": [np.float64(1.5), 2, (3, np.int64(4)), [np.array([1.0, 2.0]), [True, None]],
                  [[1, 2], [np.float32(0.5)]], {"k": (np.bool_(True),)}],
        "arr": np.arange(3),
        "scalar": np.float64(2.5),
        "deep": [[[1, 2], [3]], [[np.int32(7)]]],
        "empty": [[], [[]]],
    }
    got = _plain(doc)
    want = _oracle(doc)
    assert repr(got) == repr(want)  # types too: np.float64 -> float, tuple -> list
    assert type(got["mixed"][0]) is float
    assert type(got["mixed"][4][1][0]) is float
    # Copies, not the caller's lists: what pydantic gets cannot alias the input.
    assert got["xy"] is not xy
    assert all(a is not b for a, b in zip(got["xy"], xy, strict=True))
