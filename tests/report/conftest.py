"""A small real report: two robots over 45 points, solved, simulated, with 8 frames."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

SCENARIO: dict[str, Any] = {
    "points": {
        "grid": {"rectangle": [0.0, 0.0, 4.0, 2.0], "spacing": 0.5},
        "production": {
            "base": 0.02,
            "bumps": [{"center": [1.0, 1.8], "sigma": 0.35, "amplitude": 0.6}],
        },
    },
    "robots": [
        {
            "name": "left",
            "path": {"circle": {"center": [1.0, 1.0], "radius": 0.6}},
            "footprint": {"radius": 0.9},
            "consumption": 3.0,
            "speed": {"min": 0.05, "max": 1.0},
            "basis": {"kind": "rectangular", "count": 24},
        },
        {
            "name": "right",
            "path": {"circle": {"center": [3.0, 1.0], "radius": 0.6}},
            "footprint": {"radius": 0.9},
            "consumption": 2.0,
            "speed": {"min": 0.05, "max": 0.8},
            "basis": {"kind": "rectangular", "count": 12},
        },
    ],
}


class Built:
    """Everything a report needs, computed once per session."""

    def __init__(self) -> None:
        from persimon.controllers import solve
        from persimon.motion import SpeedProfile
        from persimon.plotting import render_frames
        from persimon.report import standard_figures
        from persimon.scenario import scenario_from_dict
        from persimon.sim import simulate

        self.scenario = scenario_from_dict(SCENARIO)
        self.solution = solve(self.scenario)
        duration = 3.0 * max(r.period for r in self.solution.robots)
        snaps = np.linspace(0.0, duration, 9)
        self.optimal = simulate(
            self.scenario, self.solution, duration, samples=100, snapshot_times=snaps
        )
        const = [SpeedProfile(r.speed.breakpoints, r.speed.v_max) for r in self.scenario.robots]
        self.constant = simulate(self.scenario, const, duration, samples=100, snapshot_times=snaps)
        self.simulations = {"optimal": self.optimal, "constant": self.constant}
        self.figures = standard_figures(self.scenario, self.solution, self.simulations)
        self.frames = render_frames(
            self.scenario, self.optimal, n_frames=None, dpi=50, progress=False
        )


@pytest.fixture(scope="session")
def built() -> Built:
    return Built()


@pytest.fixture(scope="session")
def report_file(built: Built, tmp_path_factory: pytest.TempPathFactory) -> Path:
    from persimon.report import write_report

    path = tmp_path_factory.mktemp("report") / "report.html"
    write_report(
        path,
        built.scenario,
        built.solution,
        built.simulations,
        figures=built.figures,
        frames=built.frames.pngs(),
        frame_times=built.frames.times,
        fps=8,
    )
    return path
