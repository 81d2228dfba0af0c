"""solve(): input errors, infeasibility diagnostics, verification refusing a bad answer."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.controllers import RobotProblem, Status, build_basis, solve
from persimon.controllers._objective import Optimum, Options
from persimon.controllers._solve import _constant_comparison, _verify_and_wrap
from persimon.errors import InputError

from ._helpers import arcs, problem, random_instance, robot


def test_zero_minimum_speed_is_refused_for_the_margin_objective() -> None:
    a = arcs(10.0, [[(2.0, 5.0)]])
    pb = problem(0.3, [robot("a", a, 2.0, 0.0, 2.0)])
    with pytest.raises(InputError, match=r"robots\[0\]\.speed\.min must be > 0.*without bound"):
        solve(pb)
    # minmax needs v_max only: a zero minimum speed is fine there.
    assert solve(pb, "minmax").status is Status.OPTIMAL


def test_unknown_objective_and_negative_margin_are_input_errors() -> None:
    pb = problem(0.3, [robot("a", arcs(10.0, [[(2.0, 5.0)]]), 2.0, 0.5, 2.0)])
    with pytest.raises(InputError, match="--objective"):
        solve(pb, "fastest")
    with pytest.raises(InputError, match="--min-margin"):
        solve(pb, "minmax", min_margin=-1.0)


def test_minimum_speed_too_high_names_the_point_and_the_limit() -> None:
    # Arc [0, 1) of L = 10, c = 2, p = 0.5, v in [0.9, 1]. Best alone: slow on the arc,
    # τ/T = (1/0.9) / (1/0.9 + 9) = 0.1099; 2 · 0.1099 − 0.5 = −0.28 < 0.
    pb = problem([0.5, 0.01], [robot("a", arcs(10.0, [[(0.0, 1.0)], [(4.0, 9.0)]]), 2.0, 0.9, 1.0)])
    sol = solve(pb)
    assert sol.status is Status.INFEASIBLE
    assert sol.infeasible_points == (0,)
    assert "points[0] (0, 0)" in sol.message
    assert "robots[0].speed.min = 0.9 m/s" in sol.message
    assert "-0.280" in sol.message


def test_never_covered_point_is_named() -> None:
    pb = problem([0.5, 0.2], [robot("a", arcs(10.0, [[], [(4.0, 9.0)]]), 2.0, 0.1, 1.0)])
    sol = solve(pb)
    assert sol.status is Status.INFEASIBLE
    assert "points[0] (0, 0) is never covered" in sol.message


def test_points_stable_alone_but_not_together_are_reported_from_the_lp() -> None:
    # Two points with 1 m arcs on opposite sides, v in [0.1, 1], c = 1, p = 0.5. Alone, slow
    # on its arc and fast elsewhere: τ/T = 10/(10 + 9) = 0.526 > 0.5. Together: min(α0, α1) /
    # (α0 + α1 + 8) is best at α0 = α1 = 10: 10/28 = 0.357 < 0.5, so B* = 10/28 − 0.5.
    pb = problem(
        0.5, [robot("a", arcs(10.0, [[(0.0, 1.0)], [(5.0, 6.0)]]), 1.0, 0.1, 1.0, basis="aligned")]
    )
    sol = solve(pb, then="none")
    assert sol.status is Status.INFEASIBLE
    assert sol.stability_margin == pytest.approx(10 / 28 - 0.5, rel=1e-9)
    assert set(sol.infeasible_points) == {0, 1}
    assert "stabilises every point at once" in sol.message
    assert "robots[0].speed.min" in sol.message


def test_verification_refuses_an_lp_value_that_does_not_hold_up() -> None:
    pb = random_instance(2, 30, 1)
    sol = solve(pb)
    assert sol.status is Status.OPTIMAL
    b = build_basis(pb.robots[0])
    alpha = 1.0 / sol.robots[0].profile.speed
    bad = _verify_and_wrap(
        pb,
        "margin",
        list(sol.profiles),
        [b],
        Optimum(Status.OPTIMAL, "", (alpha,), sol.lp_objective * 1.01 + 1e-3),
        Options(),
        _constant_comparison(pb),
        {},
    )
    assert bad.status is Status.ERROR
    assert "verification failed" in bad.message


def test_optimum_beats_constant_speed_and_respects_limits() -> None:
    pb = random_instance(9, 200, 2)
    sol = solve(pb)
    assert sol.status is Status.OPTIMAL
    assert sol.constant_speed is not None
    assert sol.stability_margin >= sol.constant_speed.stability_margin - 1e-12
    for rs, r in zip(sol.robots, pb.robots, strict=True):
        assert isinstance(r, RobotProblem)
        assert np.all(rs.profile.speed >= r.v_min[0] - 1e-12)
        assert np.all(rs.profile.speed <= r.v_max[0] + 1e-12)
    assert sol.slack.shape == (200,)
    assert sol.binding.size >= 1
