"""Bases: cell layouts, coefficient bounds from the limits, exact B-spline integrals."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from persimon.controllers import RobotProblem, Status, build_basis, solve
from persimon.controllers._basis import aligned_cells

from ._helpers import arcs, problem, robot


def _piecewise_robot(a, basis: str, count: int = 10, degree: int = 3) -> RobotProblem:
    # Limits: [0, 4) in [0.2, 1.0], [4, 10) in [0.5, 0.8].
    return RobotProblem(
        "a",
        a,
        np.full(a.n_points, 2.0),
        np.array([0.0, 4.0, 10.0]),
        np.array([0.2, 0.5]),
        np.array([1.0, 0.8]),
        basis=basis,
        count=count,
        degree=degree,
    )


def test_rectangular_bounds_take_the_tightest_limit_in_each_cell() -> None:
    b = build_basis(_piecewise_robot(arcs(10.0, [[(1.0, 2.0)]]), "rectangular", count=4))
    # cells [0, 2.5), [2.5, 5), [5, 7.5), [7.5, 10); cell 1 sees both pieces.
    np.testing.assert_allclose(b.lower, [1.0, 1 / 0.8, 1 / 0.8, 1 / 0.8])
    np.testing.assert_allclose(b.upper, [5.0, 2.0, 2.0, 2.0])


def test_aligned_cells_cut_at_arc_ends_and_limits_and_merge_tiny_cells() -> None:
    a = arcs(10.0, [[(1.0, 2.0)], [(1.0 + 1e-9, 6.0)], [(9.0, 11.5)]])
    b = build_basis(_piecewise_robot(a, "aligned"))
    # 1 + 1e-9 merges into 1.0 (tolerance 1e-6); 11.5 wraps to 1.5; 4.0 is a limit cut.
    assert b.knots.tolist() == [0.0, 1.0, 1.5, 2.0, 4.0, 6.0, 9.0, 10.0]
    # Gaps 1e-9, 0.5, 0.5 are all below 0.6: 1, 1 + 1e-9, 1.5 and 2 form one cluster, cut at 1.
    assert aligned_cells([a], [0.0, 10.0], 10.0, 0.6).tolist() == [0.0, 1.0, 6.0, 9.0, 10.0]


def test_bspline_is_a_partition_of_unity_with_exact_integrals() -> None:
    a = arcs(10.0, [[(0.3, 2.9)], [(8.7, 12.2)]])
    b = build_basis(_piecewise_robot(a, "bspline", count=7, degree=3))
    s = np.linspace(0, 10, 101)
    np.testing.assert_allclose(b.evaluate(np.ones(7), s), 1.0, atol=1e-12)
    np.testing.assert_allclose(b.Lambda.sum(), 10.0)
    coef = np.random.default_rng(1).uniform(1, 2, 7)
    phi = b.phi(a) @ coef
    # Independent: adaptive quadrature of the smooth slowness over each arc (unwrapped).
    for i, (lo, hi) in enumerate([(0.3, 2.9), (8.7, 12.2)]):
        val, _ = quad(
            lambda x: float(b.evaluate(coef, x)), lo, hi, limit=200, points=np.arange(0, 20, 10 / 7)
        )
        assert phi[i] == pytest.approx(val, rel=1e-10)


def test_bspline_solution_stays_within_limits_and_renders_exactly() -> None:
    a = arcs(10.0, [[(0.5, 2.0)], [(5.0, 7.5)], [(8.0, 9.0)]])
    r = _piecewise_robot(a, "bspline", count=8, degree=2)
    pb = problem([0.3, 0.2, 0.25], [r])
    sol = solve(pb)
    assert sol.status is Status.OPTIMAL
    rs = sol.robots[0]
    assert rs.coefficients is not None
    assert rs.coefficients.size == 8
    b = build_basis(r)
    s = np.linspace(0, 10, 2001)[:-1]
    v = 1.0 / b.evaluate(rs.coefficients, s)
    vmin = np.where(s < 4, 0.2, 0.5)
    vmax = np.where(s < 4, 1.0, 0.8)
    assert np.all(v >= vmin - 1e-9)
    assert np.all(v <= vmax + 1e-9)
    prof = rs.profile
    vp = prof.speed_at(s)
    assert np.all(vp >= vmin - 1e-9)
    assert np.all(vp <= vmax + 1e-9)
    # The rendering's period equals the smooth period (quadrature of the smooth slowness).
    T, _ = quad(
        lambda x: float(b.evaluate(rs.coefficients, x)),
        0,
        10,
        limit=400,
        points=np.linspace(0, 10, 9),
    )
    assert prof.period == pytest.approx(T, rel=1e-9)
    # The smooth basis cannot beat the aligned cells (optimal over all controllers).
    best = solve(pb, basis="aligned")
    assert sol.stability_margin <= best.stability_margin + 1e-9


def test_bspline_needs_enough_functions() -> None:
    from persimon.errors import InputError

    with pytest.raises(InputError, match="count >= degree"):
        build_basis(
            robot(
                "a", arcs(10.0, [[(1.0, 2.0)]]), 1.0, 0.5, 1.0, basis="bspline", count=2, degree=3
            )
        )
