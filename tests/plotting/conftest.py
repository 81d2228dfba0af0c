"""A small real scenario, its margin solution and exact simulations, shared by the figure tests.

Two robots on circles of radius 0.6 m around (1, 1) and (3, 1) with 0.9 m footprints sweep a
4 m x 2 m grid of 45 points (spacing 0.5 m): every point lies within 0.6 + 0.9 = 1.5 m of a
centre (the farthest, a corner, is sqrt(2) = 1.41 m away), so every point is covered. A hot
spot sits at (1, 1.8), just outside the top of the left circle, so the left robot's optimal
controller must slow down on the top of its circle.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

SCENARIO: dict[str, Any] = {
    "points": {
        "grid": {"rectangle": [0.0, 0.0, 4.0, 2.0], "spacing": 0.5},
        "production": {
            "base": 0.02,
            "bumps": [
                {"center": [1.0, 1.8], "sigma": 0.35, "amplitude": 0.6},
            ],
        },
    },
    "robots": [
        {
            "name": "left",
            "path": {"circle": {"center": [1.0, 1.0], "radius": 0.6}, "tolerance": 0.002},
            "footprint": {"radius": 0.9},
            "consumption": 3.0,
            "speed": {"min": 0.05, "max": 1.0},
            "basis": {"kind": "rectangular", "count": 24},
        },
        {
            "name": "right",
            "path": {"circle": {"center": [3.0, 1.0], "radius": 0.6}, "tolerance": 0.002},
            "footprint": {"radius": 0.9},
            "consumption": 2.0,
            "speed": {"min": 0.05, "max": 0.8},
            "basis": {"kind": "rectangular", "count": 12},
        },
    ],
}


def build_scenario(data: dict[str, Any] | None = None) -> Any:
    from persimon.scenario import scenario_from_dict

    return scenario_from_dict(SCENARIO if data is None else data)


@pytest.fixture(scope="session")
def scenario() -> Any:
    return build_scenario()


@pytest.fixture(scope="session")
def solution(scenario: Any) -> Any:
    from persimon.controllers import Status, solve

    sol = solve(scenario, "margin")
    assert sol.status is Status.OPTIMAL, sol.message
    return sol


@pytest.fixture(scope="session")
def simulations(scenario: Any, solution: Any) -> tuple[Any, Any]:
    """(optimal, constant max speed), 3 periods of the slower robot, 13 snapshots."""
    from persimon.motion import SpeedProfile
    from persimon.sim import simulate

    duration = 3.0 * max(r.period for r in solution.robots)
    snaps = np.linspace(0.0, duration, 13)
    opt = simulate(scenario, solution, duration, samples=200, snapshot_times=snaps)
    const = [SpeedProfile(r.speed.breakpoints, r.speed.v_max) for r in scenario.robots]
    con = simulate(scenario, const, duration, samples=200, snapshot_times=snaps)
    return opt, con


def render(fig: Any) -> None:
    """Draw ``fig`` with the Agg canvas (colours are mapped and layout done only at draw)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
