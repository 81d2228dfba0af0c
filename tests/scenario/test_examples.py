"""The example scenario files in examples/ load and are coverable."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from persimon.scenario import check_coverable, load_scenario

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize("name", ["minimal.yaml", "extensions.toml", "csv_points.yaml"])
def test_example_loads_and_is_coverable(name: str) -> None:
    sc = load_scenario(EXAMPLES / name)
    check_coverable(sc)
    assert len(sc.coverage()) == len(sc.robots)


def test_extensions_example_uses_the_extensions() -> None:
    sc = load_scenario(EXAMPLES / "extensions.toml")
    # 11 x 7 grid over the 10 x 6 polygon at spacing 1.
    assert len(sc.points) == 77
    circle, rounded, spline = sc.robots
    # Lateral limit on the circle of radius 2: sqrt(0.4 * 2) m/s.
    np.testing.assert_allclose(circle.speed.v_max, np.sqrt(0.8), rtol=1e-9)
    assert rounded.speed.v_max.min() == pytest.approx(0.6)
    assert rounded.speed.v_min.max() == pytest.approx(0.2)
    assert spline.path.curvature is not None
    assert sc.avoidance.safety_distance == 0.15


def test_csv_example_reads_its_files() -> None:
    sc = load_scenario(EXAMPLES / "csv_points.yaml")
    assert sc.points.production.tolist() == [0.1, 0.12, 0.2, 0.15, 0.1, 0.05, 0.05]
    assert sc.robots[0].path.length == pytest.approx(2 * (6 + 1.2))
    assert sc.robots[0].consumption.tolist() == [1.0, 1.0, 1.5, 1.5, 1.0, 0.8, 0.8]
