"""The acceleration SLP's determinism: snapped start, unique step LPs, exact row filter."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.controllers._accel import (
    SNAP_BITS,
    _binding_candidates,
    _solve_step,
    _Ties,
    snap,
)
from persimon.controllers._highs import Status, highs_options


class _B:  # the two attributes _Ties.of reads from a basis
    def __init__(self, upper: list[float]) -> None:
        self.upper = np.array(upper)
        self.size = len(upper)


def test_snap_rounds_the_mantissa_to_the_grid() -> None:
    q = 2.0**-SNAP_BITS
    # 1 + q/4 is a quarter of a grid step above 1: it snaps to 1; 1 + 3q/4 snaps up to 1 + q.
    # (frexp gives mantissas in [0.5, 1), so the grid near 1 = 2 × 0.5 is 2q.)
    assert snap(np.array([1.0 + q / 4]))[0] == 1.0
    assert snap(np.array([1.0 + 1.5 * q]))[0] == 1.0 + 2 * q
    x = np.array([3.7, 0.01234, 250.0])
    got = snap(x)
    assert np.all(np.abs(got - x) <= x * q)  # relative error at most one grid step
    assert np.array_equal(snap(got), got)  # idempotent
    # Starts that differ by HiGHS's rounding (1e-13 relative) snap to the same point.
    assert np.array_equal(snap(x * (1 + 1e-13)), got)


def test_a_free_coefficient_takes_the_least_variation() -> None:
    # One robot, two coefficients x = (1, 2) s/m, one row: B <= g + 1·d0 with g = 0 (so
    # B = d0, maximised at the box's top d0 = rho x0 = 0.1). d1 appears in no row: any d1
    # in [-0.2, 0.2] is optimal for B. The total variation 2 |x1 + d1 - x0 - d0| (cyclic:
    # both differences) is least with x1 + d1 as close to 1.1 as the box allows: d1 = -0.2.
    x = np.array([1.0, 2.0])
    ties = _Ties.of([_B([5.0, 5.0])])
    A = np.array([[1.0, 0.0]])
    rho = 0.1
    d_lo, d_hi = -rho * x, rho * x
    for opts in ({}, {"presolve": "off"}):
        with highs_options(**opts):  # type: ignore[arg-type]
            st, d, B = _solve_step(A, np.array([0.0]), d_lo, d_hi, None, True, x, ties)
        assert st is Status.OPTIMAL
        assert pytest.approx(0.1, abs=1e-12) == B
        np.testing.assert_allclose(d, [0.1, -0.2], atol=1e-12)


def test_the_generic_cost_breaks_a_tie_of_equal_variation() -> None:
    # x = (1, 1.5, 2), the row on d0 only: d0 = 0.1 (y0 = x0 + d0 = 1.1). For three values
    # the cyclic variation is 2 (max y − min y); y1 in [1.35, 1.65], y2 in [1.8, 2.2], so it is
    # least, 2 (1.8 − 1.1), with y2 = 1.8 (d2 = −0.2) and ANY y1 in its box: a tie. The
    # generic cost (positive on every d) takes the smallest d1 = −0.15, whatever the options.
    x = np.array([1.0, 1.5, 2.0])
    ties = _Ties.of([_B([5.0, 5.0, 5.0])])
    A = np.array([[1.0, 0.0, 0.0]])
    d_lo, d_hi = -0.1 * x, 0.1 * x
    for opts in ({}, {"presolve": "off"}):
        with highs_options(**opts):  # type: ignore[arg-type]
            st, d, _ = _solve_step(A, np.array([0.0]), d_lo, d_hi, None, True, x, ties)
        assert st is Status.OPTIMAL
        np.testing.assert_allclose(d, [0.1, -0.15, -0.2], atol=1e-12)


def test_row_filter_drops_only_rows_that_never_bind() -> None:
    # Random dense rows: every dropped row stays above the filtered LP's optimum for EVERY
    # step in the box (checked at the box's corners in the worst direction, row by row), and
    # the optimum of max B over all rows equals that over the kept rows.
    rng = np.random.default_rng(7)
    A = rng.normal(size=(300, 6))
    rhs = rng.normal(size=300) * 3.0
    d_lo, d_hi = -0.05 * np.ones(6), 0.05 * np.ones(6)
    Ak, _ = _binding_candidates(A, rhs, d_lo, d_hi, True)
    assert 0 < Ak.shape[0] < A.shape[0]
    x = np.ones(6)
    ties = _Ties.of([_B([5.0] * 6)])
    _, _, b_all = _solve_step(A, rhs, d_lo, d_hi, None, True, x, ties)  # filters inside
    # Independent: the LP on every row with scipy.
    from scipy.optimize import linprog

    res = linprog(np.r_[np.zeros(6), -1.0], A_ub=np.c_[-A, np.ones(300)], b_ub=-rhs,
                  bounds=[*zip(d_lo, d_hi, strict=True), (None, None)], method="highs")
    assert b_all == pytest.approx(-res.fun, abs=1e-9)
    kept_rows = {tuple(r) for r in Ak}
    dropped = np.array([tuple(r) not in kept_rows for r in A])
    worst = A[dropped].clip(min=0) @ d_lo + A[dropped].clip(max=0) @ d_hi - rhs[dropped]
    assert np.all(worst > -res.fun)


def test_then_fastest_under_limits_buys_laps_at_the_same_margin() -> None:
    # Two robots, 12 points, 8 cells each, limits 0.3 m/s² (the _helpers instance, seed 3).
    # Measured: the margin is the same (0.3149819) under smooth and fastest, and fastest runs
    # 494.6 laps per hour against smooth's 356.1: the step LPs' second stage is --then's.
    import dataclasses

    from persimon.controllers import solve

    from ._helpers import random_instance

    pb = random_instance(3, 12, 2, p_scale=20.0)
    pb = dataclasses.replace(pb, robots=tuple(
        dataclasses.replace(r, max_accel=np.array([0.3]), max_decel=np.array([0.3]))
        for r in pb.robots))
    smooth, fastest = solve(pb, then="smooth"), solve(pb, then="fastest")
    assert smooth.status is Status.OPTIMAL
    assert fastest.status is Status.OPTIMAL
    assert smooth.stats["acceleration"]["step_stages"] == ["margin", "smooth", "tie-break"]
    assert fastest.stats["acceleration"]["step_stages"] == ["margin", "fastest", "tie-break"]
    assert fastest.stability_margin == pytest.approx(smooth.stability_margin, rel=1e-6)
    laps = [sum(1.0 / r.period for r in s.robots) for s in (smooth, fastest)]
    assert laps[1] > 1.2 * laps[0]
    def variation(sol: object) -> float:  # cyclic total variation of the cell speeds
        return sum(float(np.sum(np.abs(np.diff(np.r_[r.profile.speed, r.profile.speed[0]]))))
                   for r in sol.robots)  # type: ignore[attr-defined]

    tv = [variation(smooth), variation(fastest)]
    assert tv[0] < tv[1]  # and smooth is the smoother one
