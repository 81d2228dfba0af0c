"""The minmax LP's predicted peak is the peak an exact long simulation reaches (theory §4.2).

Independent oracle: persimon.sim integrates the field event by event from a zero field for
200 laps; after that the single-robot field is T-periodic, so the peak of the last laps is the
steady-state peak. The crossing point of the bow tie is covered by two arcs, so its exact peak
lies well below the one-arc bound p (T − τ) the paper's LP would use.
"""

from __future__ import annotations

import numpy as np
import pytest

from persimon.controllers import Status, solve
from persimon.scenario import scenario_from_dict
from persimon.sim import simulate

BOW_TIE = {
    "points": {
        "xy": [[0, 0], [2, 1], [-2, -1], [2, -1], [-2, 1], [0, 0.6]],
        "production": [0.2, 0.1, 0.1, 0.1, 0.1, 0.15],
    },
    "robots": [
        {
            "name": "r",
            "path": {"waypoints": [[-3, -1.5], [3, 1.5], [3, -1.5], [-3, 1.5]]},
            "footprint": {"radius": 0.9},
            "consumption": 1.5,
            "speed": {"min": 0.05, "max": 1.0},
            "basis": {"kind": "aligned"},
        }
    ],
}


def test_predicted_peak_equals_the_simulated_steady_peak_on_a_self_crossing_path() -> None:
    sc = scenario_from_dict(BOW_TIE)
    arcs = sc.coverage()[0]
    assert arcs.counts()[0] == 2  # the crossing point: two arcs
    sol = solve(sc, "minmax", min_margin=0.01)
    assert sol.status is Status.OPTIMAL
    profiles = {r.name: r.profile for r in sol.robots}
    T = sol.robots[0].period
    warm = simulate(sc, profiles, 197 * T)
    late = simulate(sc, profiles, 3 * T, initial_field=np.asarray(warm.final_field))
    assert late.peak_field == pytest.approx(sol.predicted_max_field, rel=1e-9)
    one_arc_bound = 0.2 * (T - float(arcs.tau(sol.robots[0].profile)[0]))
    assert late.peak_per_point[0] < 0.6 * one_arc_bound
    assert sol.stability_margin >= 0.01 - 1e-9
