"""``persimon solve --avoid-collisions``: plans with worst-case stop-and-go waiting (theory §5)."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from persimon.cli import app
from persimon.controllers import load_solution
from persimon.scenario import load_scenario

# Two unit-speed-ish loops whose circles cross twice: robots must take turns at two zones.
CROSSING = """
points:
  grid: {rectangle: [-3, -1, 3, 1], spacing: 0.5}
  production: 0.05
robots:
  - name: a
    path: {circle: {center: [-1.2, 0], radius: 2.0}}
    footprint: {radius: 1.3}
    consumption: 1.0
    speed: {min: 0.1, max: 1.0}
    basis: {kind: rectangular, count: 24}
  - name: b
    path: {circle: {center: [1.2, 0], radius: 2.0}}
    footprint: {radius: 1.3}
    consumption: 1.0
    speed: {min: 0.1, max: 1.0}
    basis: {kind: rectangular, count: 24}
    start: 3.0
"""


def _run(tmp_path: Path, *extra: str) -> tuple[int, str, Path]:
    sc = tmp_path / "crossing.yaml"
    sc.write_text(CROSSING)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out), *extra])
    return res.exit_code, res.output, out


def test_guaranteed_margin_is_written_and_survives_reloading(tmp_path: Path) -> None:
    code, text, out = _run(tmp_path, "--avoid-collisions")
    assert code == 0, text
    assert "guaranteed stability margin" in text
    doc = json.loads(out.read_text())
    waiting = doc["waiting_per_lap"]
    assert set(waiting) == {"a", "b"}
    assert all(w > 0 for w in waiting.values())  # the paths cross: somebody may wait
    # Independent recomputation of the guarantee from the speeds alone:
    # B = min_q Σ_r c τ_r / (T_r + Δ_r) − p, with τ from the exact coverage arcs.
    sc = load_scenario(tmp_path / "crossing.yaml")
    arcs = sc.coverage()
    rate = 0.0
    for r, robot in enumerate(doc["robots"]):
        sol_r = load_solution(out).robots[r]
        tau = arcs[r].tau(sol_r.profile)
        rate = rate + 1.0 * tau / (sol_r.profile.period + waiting[robot["name"]])
    guaranteed = float((rate - 0.05).min())
    assert abs(guaranteed - doc["stability_margin"]) < 1e-9
    assert guaranteed < doc["stats"]["nominal_margin"]
    # load_solution reads waiting_per_lap and recomputes the same guaranteed margin
    assert abs(load_solution(out, sc).stability_margin - doc["stability_margin"]) < 1e-12


def test_avoid_collisions_refuses_minmax(tmp_path: Path) -> None:
    code, text, out = _run(tmp_path, "--avoid-collisions", "--objective", "minmax")
    assert code == 2
    assert "--avoid-collisions plans the margin objective" in text
    assert not out.exists()


def test_unknown_policy_exits_2(tmp_path: Path) -> None:
    code, text, out = _run(tmp_path, "--avoid-collisions", "--policy", "random")
    assert code == 2
    assert "policy must be one of" in text
    assert not out.exists()


def test_policy_without_avoid_collisions_is_refused_not_ignored(tmp_path: Path) -> None:
    code, text, out = _run(tmp_path, "--policy", "tightest-margin")
    assert code == 2
    assert "--policy tightest-margin needs --avoid-collisions" in text
    assert not out.exists()


def test_simulate_and_zones_refuse_a_policy_that_would_be_ignored(tmp_path: Path) -> None:
    code, _, sol = _run(tmp_path)
    assert code == 0
    sc = tmp_path / "crossing.yaml"
    sim = tmp_path / "sim.json"
    res = CliRunner().invoke(app, ["simulate", str(sc), "--solution", str(sol), "--duration",
                                   "50", "--policy", "fcfs", "-o", str(sim)])
    assert res.exit_code == 2
    assert "--policy fcfs needs --avoid-collisions" in res.output
    assert not sim.exists()
    zones = tmp_path / "zones.json"
    res = CliRunner().invoke(app, ["zones", str(sc), "--policy", "fcfs", "-o", str(zones)])
    assert res.exit_code == 2
    assert "--policy fcfs needs --solution" in res.output
    assert not zones.exists()
    # with what they need, the same policies run
    res = CliRunner().invoke(app, ["simulate", str(sc), "--solution", str(sol), "--duration",
                                   "50", "--avoid-collisions", "--policy", "tightest-margin",
                                   "-o", str(sim)])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(app, ["zones", str(sc), "--solution", str(sol), "--policy",
                                   "tightest-margin", "-o", str(zones)])
    assert res.exit_code == 0, res.output


# Two perpendicular loops through one crossing, whose worst-case waiting (14.5 s and 40.6 s per
# lap) leaves no controller a positive margin: the re-planning LP is infeasible. That is what
# the layout allows, not a solver failure: the best plan found (the plain optimum) is written
# with its (negative) guaranteed margin and said to be no guarantee. Exit 4 before.
NO_GUARANTEE = """
points:
  xy: [[0, 0], [2, 0], [4, 0], [0, 2], [0, 4], [0.3, 2], [-2, 0], [0, -2], [1.2, 1.2]]
  production: [0.05, 0.05, 0.05, 0.05, 0.05, 0.2, 0.05, 0.05, 0.01]
robots:
  - name: east
    path: {waypoints: [[-3, -0.5], [5, -0.5], [5, 0.5], [-3, 0.5]]}
    footprint: {radius: 0.8}
    consumption: 1.0
    speed: {min: 0.1, max: 1.0}
    basis: {kind: rectangular, count: 30}
  - name: north
    path: {waypoints: [[-0.5, -3], [0.5, -3], [0.5, 5], [-0.5, 5]]}
    footprint: {radius: 0.8}
    consumption: 1.0
    speed: {min: 0.1, max: 1.0}
    basis: {kind: rectangular, count: 30}
"""


def test_an_infeasible_replan_keeps_the_best_plan_and_says_there_is_no_guarantee(
    tmp_path: Path,
) -> None:
    from persimon.avoidance import avoidance_plan
    from persimon.controllers import Status, solve

    sc_path = tmp_path / "cross.yaml"
    sc_path.write_text(NO_GUARANTEE)
    sc = load_scenario(sc_path)
    plan = avoidance_plan(sc)
    # The planner's own check: with the plan's waiting, the margin LP has no solution at all.
    replan = solve(sc, "margin", waiting_per_lap=dict(plan.waiting))
    assert replan.status is Status.INFEASIBLE
    assert plan.guaranteed_margin < 0 < plan.nominal_margin
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc_path), "-o", str(out), "--avoid-collisions"])
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())  # rich wraps lines at the terminal width
    assert "no guarantee" in text
    assert "try --policy tightest-margin" in text
    res2 = CliRunner().invoke(app, ["solve", str(sc_path), "-o", str(tmp_path / "s2.json"),
                                    "--avoid-collisions", "--policy", "tightest-margin"])
    assert res2.exit_code == 0, res2.output
    text2 = " ".join(res2.output.split())
    assert "no guarantee" in text2
    assert "try --policy" not in text2  # not the policy it already planned for
    doc = json.loads(out.read_text())
    assert doc["stability_margin"] == plan.guaranteed_margin
    assert doc["stats"]["nominal_margin"] == plan.nominal_margin
