"""Results own their plots: ``.plot()`` on Scenario, Solution and SimulationResult delegates to
persimon.plotting and draws the object's own numbers."""

from __future__ import annotations

import numpy as np

from persimon.controllers import solve
from persimon.scenario import scenario_from_dict
from persimon.sim import simulate

DOC = {
    "points": {"xy": [[0, 0], [1, 0], [2, 0], [3, 0]], "production": 0.1},
    "robots": [
        {
            "name": "r1",
            "path": {"waypoints": [[-1, -0.5], [4, -0.5], [4, 0.5], [-1, 0.5]]},
            "footprint": {"radius": 0.8},
            "consumption": 2.0,
            "speed": {"min": 0.1, "max": 1.0},
            "basis": {"kind": "rectangular", "count": 12},
        }
    ],
}


def test_scenario_solution_and_simulation_plot_their_own_data() -> None:
    sc = scenario_from_dict(DOC)
    sol = solve(sc, "margin")
    sim = simulate(sc, {r.name: r.profile for r in sol.robots}, 200.0)

    art = sc.plot()
    assert art.points.get_offsets().shape == (4, 2)

    speed = sol.plot(scenario=sc)
    steps = sol.plot()
    b, v = sol.robots[0].profile.breakpoints, sol.robots[0].profile.speed
    x, y = steps[0].get_data()
    assert np.allclose(x, b)
    assert np.allclose(y[:-1], v)
    # the full figure colours the path by the same speeds
    assert set(np.round(speed.path.get_array(), 9)) <= set(np.round(v, 9))
    assert speed.path_ax is not None

    lines = sim.plot().lines
    assert np.allclose(lines[0].get_xydata(), np.column_stack([sim.times, sim.max_field]))
