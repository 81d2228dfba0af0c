"""What a run really did (laps, stops, distances) and the warning when waiting undoes a plan."""

from __future__ import annotations

from types import SimpleNamespace as Ns
from typing import Any

import numpy as np

from persimon.report import render_report, run_facts, waiting_warning


def test_min_distance_against_dense_sampling(built: Any) -> None:
    facts = run_facts(built.scenario, built.optimal)
    (pair, d), = facts.min_distance.items()
    assert pair == ("left", "right")
    # Independent oracle: positions sampled every millisecond from the trajectories.
    sc, sim = built.scenario, built.optimal
    t = np.arange(0.0, sim.duration, 1e-3)
    pos = [
        np.asarray(r.path.point_at(np.interp(t, tr.t, tr.s)))
        for r, tr in zip(sc.robots, sim.trajectories, strict=True)
    ]
    sampled = float(np.min(np.linalg.norm(pos[0] - pos[1], axis=1)))
    # Centres 2 m apart, radii 0.6 m: never closer than 0.8 m.
    assert 0.8 - 1e-9 <= d <= sampled + 1e-12
    assert sampled - d < 1e-3  # the robots move under 1 m/s: 1 ms moves them under 1 mm
    # Without stops: the run lasts 3 periods of the slower robot, so it drives 3 laps; the
    # other drives floor(duration / T) whole laps and part of one more.
    for r in built.solution.robots:
        assert facts.stops[r.name] == 0
        assert facts.waiting_share[r.name] == 0.0
        assert int(facts.laps[r.name]) == int(sim.duration / r.period + 1e-9)
    slow = max(built.solution.robots, key=lambda r: r.period)
    assert abs(facts.laps[slow.name] - 3.0) < 1e-9


def _stopped(built: Any, wait: float) -> Any:
    """The optimal run with robot 'left' held ``wait`` s after its first lap."""
    left = built.solution.robots[0]
    T, L = left.period, left.path_length
    tr = Ns(t=np.array([0.0, T, T + wait, 2 * T + wait]), s=np.array([0.0, L, L, 2 * L]),
            length=L)
    right = built.optimal.trajectories[1]
    return Ns(robot_names=("left", "right"), trajectories=(tr, right), duration=2 * T + wait,
              peak_field=1.0, final_field=np.zeros(len(built.scenario.points.xy)))


def test_waiting_that_undoes_the_plan_is_warned_about(built: Any) -> None:
    profiles = [r.profile for r in built.solution.robots]
    assert waiting_warning(built.scenario, profiles, built.optimal) is None  # no stops
    sim = _stopped(built, 1000.0)
    facts = run_facts(built.scenario, sim)
    assert facts.stops["left"] == 1
    left = built.solution.robots[0]
    assert abs(facts.waiting_share["left"] - 1000.0 / (2 * left.period + 1000.0)) < 1e-12
    assert facts.laps["left"] == 2.0
    text = waiting_warning(built.scenario, profiles, sim)
    # 1000 s per two laps: 500 s per lap, which no margin survives.
    assert text is not None
    assert "left 500 s" in text
    page = render_report(built.scenario, built.solution, {"held": sim})
    assert 'id="plan-warning"' in page
    # A short wait leaves the plan ahead of constant speed: no warning.
    assert waiting_warning(built.scenario, profiles, _stopped(built, 1e-3)) is None


def test_simulation_table_shows_laps_stops_and_distances(built: Any) -> None:
    page = render_report(built.scenario, built.solution, built.simulations)
    table = page[page.index('<table id="simulation-table">'):]
    table = table[: table.index("</table>")]
    for head in ("laps driven", "stops (share of time waiting)", "min distance (m)"):
        assert head in table
    d = run_facts(built.scenario, built.optimal).min_distance[("left", "right")]
    assert f"left–right {d:.3g}" in table
    assert "left 0 (0.0%)" in table


def test_demo_simulation_files_carry_stops_and_min_distance(built: Any) -> None:
    from persimon.demo._pipeline import _robot_extra
    from persimon.sim._files import simulation_to_dict

    sim = built.optimal
    doc = simulation_to_dict(sim, robot_extra=_robot_extra(built.scenario, sim, {}))
    d = run_facts(built.scenario, sim).min_distance[("left", "right")]
    for entry, other in zip(doc["robots"], ("right", "left"), strict=True):
        assert entry["stops"] == []
        assert entry["min_distance"] == {other: d}
