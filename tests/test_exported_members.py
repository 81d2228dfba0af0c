"""Every sub-package re-exports its public names in one sorted ``__all__`` (style rule 1)."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

PACKAGES = [
    "persimon",
    "persimon.errors",
    "persimon.geometry",
    "persimon.scenario",
    "persimon.motion",
    "persimon.controllers",
    "persimon.sim",
    "persimon.avoidance",
    "persimon.runtime",
    "persimon.plotting",
    "persimon.report",
    "persimon.env",
    "persimon.sweep",
    "persimon.ros2",
]


@pytest.mark.parametrize("name", PACKAGES)
def test_all_is_sorted_and_resolvable(name: str) -> None:
    module = importlib.import_module(name)
    exported = list(getattr(module, "__all__", []))
    assert exported, f"{name} exports nothing"
    assert exported == sorted(exported), f"{name}.__all__ is not sorted"
    for member in exported:
        assert hasattr(module, member), f"{name}.__all__ names {member!r}, which is missing"
    public = {n for n in vars(module) if not n.startswith("_")}
    private_modules = {n for n in public if isinstance(getattr(module, n), type(sys))}
    # anything public that is not a sub-module must be exported
    undeclared = public - set(exported) - private_modules - {"annotations"}
    assert not undeclared, f"{name} has public names missing from __all__: {sorted(undeclared)}"


def test_core_import_does_not_pull_in_matplotlib_or_zenoh() -> None:
    code = (
        "import sys, persimon, persimon.geometry, persimon.scenario, persimon.controllers, "
        "persimon.sim; print('matplotlib' in sys.modules, 'zenoh' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
