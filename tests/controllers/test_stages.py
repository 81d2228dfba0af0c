"""Second stages (``then``): kept optimum, smooth / fastest, minmax margin, reproducibility."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from persimon.cli import app
from persimon.controllers import Status, solve
from persimon.controllers._highs import highs_options
from persimon.demo import demo_scenario
from persimon.errors import InputError
from persimon.scenario import scenario_from_dict

from ._helpers import arcs, problem, robot
from .test_aisle import aisle

GAP = 1e-6


def _free_robot_problem():  # type: ignore[no-untyped-def]
    # Robot a covers point 0 on [2, 5) of L = 10 (c = 2, v in [0.5, 2]); robot b covers
    # point 1 on its whole loop [0, 10] (c = 1), so τ_b/T_b = 1 whatever b's speeds: b's
    # profile is free in the margin LP. Point 1 gets 1 − p_1 = 0.9 from b; point 0 gets
    # B* = 2·6/9.5 − 0.3 = 0.963 from a alone (b does not cover it), so B* = 0.9 from point 1
    # and a is free too within τ_a/T_a >= 0.6 (0.9 + 0.3 = 2 τ/T).
    a = robot("a", arcs(10.0, [[(2.0, 5.0)], []]), 2.0, 0.5, 2.0, count=10)
    b = robot("b", arcs(10.0, [[], [(0.0, 10.0)]]), 1.0, 0.25, 1.0, count=8, index=1)
    return problem([0.3, 0.1], [a, b])


def test_smooth_makes_a_free_robot_constant_and_keeps_the_margin() -> None:
    sol = solve(_free_robot_problem())
    assert sol.status is Status.OPTIMAL
    assert sol.stability_margin == pytest.approx(0.9, rel=2 * GAP)
    assert sol.stability_margin <= 0.9 + 1e-12
    # Total variation 0 is possible for b (any constant speed): smooth must find it.
    vb = sol.robots[1].profile.speed
    assert np.ptp(vb) <= 1e-9 * vb.max()
    stages = [s["stage"] for s in sol.stats["stages"]]
    assert stages == ["margin", "smooth", "tie-break"]
    assert all(s["seconds"] >= 0 for s in sol.stats["stages"])
    assert sol.stats["stages"][0]["objective"] == pytest.approx(0.9, rel=1e-9)


def test_fastest_drives_a_free_robot_at_v_max() -> None:
    # Σ 1/T_r is largest with b at v_max = 1 everywhere: T_b = 10 s.
    # The tie-break may give back GAP of Σ 1/T ≈ 0.214, i.e. 2.1e-7 of t_b = 0.1 (2.1e-6 rel).
    sol = solve(_free_robot_problem(), then="fastest")
    assert sol.status is Status.OPTIMAL
    assert sol.robots[1].period == pytest.approx(10.0, rel=1e-5)
    # ... and those 2.1e-6 s may sit in one 1.25 m cell: Δv/v up to 2.1e-6/1.25 = 1.7e-5.
    np.testing.assert_allclose(sol.robots[1].profile.speed, 1.0, rtol=2e-5)
    # a must keep τ_a/T_a >= 0.6 (see above) and is otherwise as fast as possible: slow arc
    # cells would help nothing, so with α_in = x on 3 m and 0.5 on 7 m, 3x/(3x + 3.5) = 0.6
    # gives x = 1.75 and T_a = 5.25 + 3.5 = 8.75 s (Σ 1/T: 0.1 + 1/8.75).
    assert sol.robots[0].period == pytest.approx(8.75, rel=1e-5)
    assert sol.stats["stages"][1]["objective"] == pytest.approx(0.1 + 1 / 8.75, rel=1e-5)


def test_none_is_the_first_stage_only() -> None:
    sol = solve(_free_robot_problem(), then="none")
    assert [s["stage"] for s in sol.stats["stages"]] == ["margin"]
    assert sol.stability_margin == pytest.approx(0.9, rel=1e-9)


def test_minmax_second_stage_maximises_the_margin_at_the_optimal_peak() -> None:
    # One arc [2, 5) of L = 10, c = 2, p = 0.3, v in [0.5, 2]: the peak p·7·α_out is least at
    # α_out = 0.5 (Z̄* = 1.05) whatever α_in, so the first stage leaves α_in free. At that
    # peak the margin 2·3α_in/(3α_in + 3.5) − 0.3 is largest at α_in = 2: 12/9.5 − 0.3.
    pb = problem(0.3, [robot("a", arcs(10.0, [[(2.0, 5.0)]]), 2.0, 0.5, 2.0, count=10)])
    sol = solve(pb, "minmax")
    assert sol.status is Status.OPTIMAL
    assert sol.predicted_max_field == pytest.approx(1.05, rel=2 * GAP)
    assert sol.stability_margin == pytest.approx(12 / 9.5 - 0.3, rel=1e-5)
    assert [s["stage"] for s in sol.stats["stages"]] == ["minmax", "margin", "smooth", "tie-break"]


def test_bad_then_and_gap_are_input_errors(tmp_path: Path) -> None:
    pb = _free_robot_problem()
    with pytest.raises(InputError, match="--then must be one of smooth, fastest, none"):
        solve(pb, then="slowest")
    with pytest.raises(InputError, match=r"--optimality-gap must be a relative gap in \[0, 1\)"):
        solve(pb, optimality_gap=-1e-3)
    scen = tmp_path / "s.json"
    scen.write_text(json.dumps(aisle()))
    out = tmp_path / "o.json"
    res = CliRunner().invoke(app, ["solve", str(scen), "-o", str(out), "--then", "x"])
    assert res.exit_code == 2
    assert "--then must be one of" in res.output
    assert not out.exists()


def test_cli_then_and_gap_reach_the_solution_file(tmp_path: Path) -> None:
    scen = tmp_path / "s.json"
    scen.write_text(json.dumps(aisle()))
    out = tmp_path / "o.json"
    res = CliRunner().invoke(
        app, ["solve", str(scen), "-o", str(out), "--then", "fastest", "--optimality-gap", "1e-4"]
    )
    assert res.exit_code == 0, res.output
    stages = json.loads(out.read_text())["stats"]["stages"]
    assert [s["stage"] for s in stages] == ["margin", "fastest", "tie-break"]
    first = stages[0]["objective"]
    margin = json.loads(out.read_text())["stability_margin"]
    assert first * (1 - 1e-4) - 1e-6 <= margin <= first + 1e-9


def _profiles(sc: object, **opts: object) -> np.ndarray:
    with highs_options(**opts):  # type: ignore[arg-type]
        sol = solve(sc)
    assert sol.status is Status.OPTIMAL, sol.message
    return np.concatenate([r.profile.speed for r in sol.robots])


def _demo_without_accel_limits():  # type: ignore[no-untyped-def]
    import yaml

    from persimon.demo import demo_scenario_text

    doc = yaml.safe_load(demo_scenario_text())
    for r in doc["robots"]:
        r["speed"].pop("max_accel", None)
        r["speed"].pop("max_decel", None)
    return scenario_from_dict(doc)


@pytest.mark.parametrize("which", ["demo", "aisle"])
def test_same_profile_with_threads_and_presolve(which: str) -> None:
    # The LP stages (the demo's cells without its acceleration limits; the aisle case). The
    # tie-break's vertex is unique, but the rows that keep the earlier optima get their
    # right-hand sides from those optima, which HiGHS finds to its tolerances (1e-7): runs
    # that take different paths (presolve off changes the first stage's vertex) end a little
    # apart, by what HiGHS's primal feasibility tolerance lets those rows (scaled to order
    # one) move the profile. Measured on the demo: 7.8e-10 m/s with the smooth stage's dual
    # start (round 7), 1.9e-9 with its primal start (round 8, docs/controllers.md "Solver");
    # the aisle 0.
    from persimon.controllers._highs import new_highs

    eps_p = float(new_highs().getOptionValue("primal_feasibility_tolerance")[1])
    sc = _demo_without_accel_limits() if which == "demo" else scenario_from_dict(aisle())
    ref = _profiles(sc)
    for opts in ({"threads": 2}, {"presolve": "off"}, {"presolve": "on"}):
        got = _profiles(sc, **opts)
        assert got.shape == ref.shape
        np.testing.assert_allclose(got, ref, rtol=eps_p, atol=0, err_msg=str(opts))


def test_same_profile_with_threads_and_presolve_under_acceleration_limits() -> None:
    # With the demo's 0.5 m/s² limits the plan comes from the sequential LP (controllers/
    # _accel.py), which is path dependent: starts 1e-13 apart ended 1e-8 apart after 40 steps
    # and then took different steps (31 of 112 cells differed, by up to 0.48 m/s, before the
    # start was snapped and the step LPs made unique). Now every option gives the same plan.
    sc = demo_scenario()
    ref = _profiles(sc)
    for opts in ({"threads": 2}, {"presolve": "off"}):
        got = _profiles(sc, **opts)
        assert got.shape == ref.shape
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9, err_msg=str(opts))
    assert solve(sc).stability_margin < _demo_unlimited_margin()  # limits cost margin here


def _demo_unlimited_margin() -> float:
    return float(solve(_demo_without_accel_limits()).stability_margin)


def test_aligned_cells_get_the_stages_and_one_profile() -> None:
    # The demo's cells on the aligned basis (2096 / 977 / 895 cells) go through the prefix-time
    # LP; its first stage alone returned HiGHS's vertex: speeds 0.9 m/s apart with presolve on
    # and off (measured before the stages were added). With --then smooth and the tie-break on
    # the full prefix program every option gives the same profile, to what HiGHS's primal
    # feasibility tolerance lets the kept rows (scaled to order one) move it: measured 3.2e-9
    # relative before round 8, 2.2e-8 after (dedupe_rows then merged 31 more duplicate rows,
    # and presolve off took another path), against the tolerance's 1e-7.
    sc = _demo_without_accel_limits()
    with highs_options():
        ref_sol = solve(sc, basis="aligned")
    assert [s["stage"] for s in ref_sol.stats["stages"]] == ["margin", "smooth", "tie-break"]
    assert all(s["status"] == "optimal" for s in ref_sol.stats["stages"])
    ref = np.concatenate([r.profile.speed for r in ref_sol.robots])
    got = np.concatenate([r.profile.speed
                          for r in _solve_with(sc, presolve="off", basis="aligned").robots])
    from persimon.controllers._highs import new_highs

    eps_p = float(new_highs().getOptionValue("primal_feasibility_tolerance")[1])
    np.testing.assert_allclose(got, ref, rtol=eps_p, atol=0)
    # Smooth: the circle robot serves nothing that binds and runs at one speed.
    circle = ref_sol.robots[1].profile.speed
    assert np.ptp(circle) <= 1e-9 * np.max(circle)
    # The margin given away stays within the gap of the first stage's.
    first = ref_sol.stats["stages"][0]["objective"]
    assert first * (1 - 1e-6) - 1e-9 <= ref_sol.stability_margin <= first + 1e-9


def _solve_with(sc: object, **opts: object):  # type: ignore[no-untyped-def]
    basis = opts.pop("basis", None)
    with highs_options(**opts):  # type: ignore[arg-type]
        return solve(sc, basis=basis)  # type: ignore[arg-type]


def test_many_aligned_cells_skip_the_stages_and_say_so(monkeypatch: pytest.MonkeyPatch) -> None:
    # Above MAX_STAGE_CELLS the stages are not run (they grow faster than the first stage):
    # the solution says so in its stages record. The demo's 3968 aligned cells are "many" here.
    import persimon.controllers._prefix_stages as ps

    monkeypatch.setattr(ps, "MAX_STAGE_CELLS", 1000)
    st = solve(_demo_without_accel_limits(), basis="aligned").stats["stages"]
    assert [s["status"] for s in st] == ["optimal", "skipped"]
    assert st[1]["stage"] == "smooth"
    assert "3968 cells > 1000" in st[1]["message"]
