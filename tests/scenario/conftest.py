"""Fixtures shared by the scenario tests."""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from ._helpers import MINIMAL, assert_same_scenario, write_doc


@pytest.fixture
def doc() -> dict[str, Any]:
    """A fresh deep copy of the minimal document (tests mutate it)."""
    return copy.deepcopy(MINIMAL)


@pytest.fixture
def write(tmp_path: Path) -> Callable[[dict[str, Any], str], Path]:
    """``write(doc, "name.yaml")`` writes a document into ``tmp_path``."""

    def _write(doc: dict[str, Any], name: str = "scenario.yaml") -> Path:
        return write_doc(tmp_path / name, doc)

    return _write


@pytest.fixture
def same() -> Callable[..., None]:
    """``same(a, b)`` asserts two scenarios are equal (see ``assert_same_scenario``)."""
    return assert_same_scenario
