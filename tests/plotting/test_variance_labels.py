"""A Kalman scenario's figures and report say variance, on the same figures (theory §9)."""

from __future__ import annotations

import numpy as np

from persimon.controllers import solve_kalman
from persimon.plotting import field_word, plot_field_snapshot, plot_field_surface
from persimon.report._figures import standard_figures
from persimon.scenario import scenario_from_dict
from persimon.sim import simulate

DOC = {
    "points": {"xy": [[2.0, 0.0], [0.5, 0.2], [3.5, 3.0]], "production": 0.0},
    "robots": [{"name": "r", "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},
                "footprint": {"radius": 1.0}, "consumption": 1.0,
                "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "rectangular", "count": 8}}],
    "field": {"model": "kalman", "process_noise": [1.0, 0.2, 0.5], "measurement_noise": 10.0},
}


def test_kalman_figures_say_variance() -> None:
    sc = scenario_from_dict(DOC)
    lin = dict(DOC)
    del lin["field"]
    assert field_word(sc) == "variance"
    assert field_word(scenario_from_dict(lin)) == "field"
    z = np.array([1.0, 2.0, 3.0])
    surf = plot_field_surface(sc, z)
    assert surf.ax.get_zlabel() == "variance"
    assert "variance" in surf.ax.get_title().lower()
    snap = plot_field_snapshot(sc, z)
    assert snap.ax.get_title() == "Variance: circle area proportional to the variance"
    sol = solve_kalman(sc)
    sim = simulate(sc, sol, 5 * sol.robots[0].period, samples=20)
    figs = standard_figures(sc, sol, {"optimal": sim})
    captions = {k: c for k, (c, _) in figs.items()}
    assert "variance" in captions["surface"]
    assert "variance" in captions["snapshots"]
    assert "variance" in captions["max-field"]
    assert figs["max-field"][1].axes[0].get_ylabel() == "max variance over points"
