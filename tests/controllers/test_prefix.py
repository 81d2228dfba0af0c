"""Prefix-time margin LP (aligned cells) against today's Φ-row LP and hand-derived values."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from persimon.controllers import ControlProblem, RobotProblem, Status, build_basis, solve
from persimon.controllers._margin import solve_margin_lp
from persimon.controllers._objective_margin import point_rows
from persimon.controllers._overlap import interval_overlap
from persimon.controllers._prefix import prefix_map, share_group_time, solve_prefix_margin_lp
from persimon.controllers._verify import counted_points

from ._helpers import arcs, problem, random_instance, robot


def test_prefix_map_matches_the_overlap_of_every_cell() -> None:
    # Oracle: with Y_k = Σ_{j<k} Λ_j y_j, row k of prefix_map · Y must equal the exact overlap
    # Σ_j |[lo, hi) ∩ S_j| y_j (interval_overlap, which clips every cell).
    rng = np.random.default_rng(3)
    L = 7.0
    knots = np.concatenate(([0.0], np.sort(rng.uniform(0, L, 30)), [L]))
    lo = rng.uniform(-L, 2 * L, 500)
    lo[5:10] = knots[3:8]  # starts exactly on breakpoints
    hi = lo + rng.uniform(0, L, 500)
    hi[:5] = lo[:5] + L  # whole loops
    hi[10:15] = knots[10:15] + L  # ends on breakpoints, one lap on
    lo[10:15] = knots[4:9] + L
    y = rng.uniform(0.1, 2.0, knots.size - 1)
    Y = np.cumsum(np.diff(knots) * y)
    np.testing.assert_allclose(
        prefix_map(knots, L, lo, hi) @ Y, interval_overlap(lo, hi, knots, L) @ y, atol=1e-12
    )
    # O(1) entries per interval whatever its length: at most 5 (two per end, plus Y_J when
    # the interval wraps past L).
    assert np.max(np.diff(prefix_map(knots, L, lo, hi).indptr)) <= 5


def test_share_group_time_keeps_each_group_time_within_the_limits() -> None:
    # Group 0 = cells 0, 1 (Λ = 1, 2; α ∈ [0.5, 1] and [0.5, 2]): 3.5 s. The low end takes
    # 0.5 + 1 = 1.5 s, the span is 0.5 + 3 = 3.5 s, so θ = 2/3.5 and α = (0.5 + θ/2, 0.5 + 1.5θ).
    lam = np.array([1.0, 2.0, 1.0])
    lo = np.array([0.5, 0.5, 0.5])
    hi = np.array([1.0, 2.0, 4.0])
    a = share_group_time(np.array([3.5, 2.0]), np.array([0, 0, 1]), lam, lo, hi)
    th = 2 / 3.5
    np.testing.assert_allclose(a, [0.5 + 0.5 * th, 0.5 + 1.5 * th, 2.0])
    assert float(lam[:2] @ a[:2]) == pytest.approx(3.5)


def _classic(pb: ControlProblem) -> float:
    bases = [build_basis(r) for r in pb.robots]
    idx = np.flatnonzero(counted_points(pb))
    G = point_rows(pb, [b.phi(r.arcs) for b, r in zip(bases, pb.robots, strict=True)], idx)
    res = solve_margin_lp(G, pb.production[idx], bases, waiting=np.asarray(pb.waiting))
    assert res.status is Status.OPTIMAL
    return res.margin


def _piecewise(r: RobotProblem, rng: np.random.Generator) -> RobotProblem:
    L = r.length
    b = np.array([0.0, 0.3 * L, 0.55 * L, L])
    return dataclasses.replace(
        r, limit_breakpoints=b, v_min=rng.uniform(0.1, 0.4, 3), v_max=rng.uniform(0.8, 1.5, 3),
        max_accel=None, max_decel=None,
    )


@pytest.mark.parametrize("seed", range(12))
def test_prefix_lp_equals_the_phi_row_lp(seed: int) -> None:
    # Same optimum to 1e-9 as today's formulation on random aligned instances: wrap-around
    # arcs, several arcs per point, piecewise speed limits (breakpoints no point refers to are
    # merged away), merge tolerances that leave arc ends inside cells, waiting per lap, a robot
    # that does not serve some points (c = 0), with and without row generation.
    rng = np.random.default_rng(seed)
    pb = random_instance(seed, 40, 1 + seed % 3, max_arcs=3, p_scale=0.3)
    robots = []
    for r in pb.robots:
        r = dataclasses.replace(r, basis="aligned", merge_tolerance=[1e-6, 0.05, 0.3][seed % 3])
        if seed % 2:
            r = _piecewise(r, rng)
        c = r.consumption.copy()
        c[rng.random(c.size) < 0.1] = 0.0
        robots.append(dataclasses.replace(r, consumption=c))
    wait = rng.uniform(0, 2, len(robots)) if seed % 4 == 1 else None
    pb = dataclasses.replace(pb, robots=tuple(robots), waiting=wait)
    want = _classic(pb)
    bases = [build_basis(r) for r in pb.robots]
    idx = np.flatnonzero(counted_points(pb))
    for rg, first in ((False, 250), (True, 4)):
        res = solve_prefix_margin_lp(pb, idx, bases, row_generation=rg, initial_rows=first)
        assert res.status is Status.OPTIMAL
        assert res.margin == pytest.approx(want, abs=1e-9)
        for b, a in zip(bases, res.coefficients, strict=True):
            assert np.all((a >= b.lower) & (a <= b.upper))
    # The public path goes through the prefix LP and is verified; its first stage alone is
    # the same optimum, and the default stages give away at most --optimality-gap (1e-6).
    sol = solve(pb, then="none")
    smooth = solve(pb)
    if want > 1e-9:
        assert sol.status is Status.OPTIMAL
        assert sol.stability_margin == pytest.approx(want, abs=1e-9)
        assert smooth.status is Status.OPTIMAL
        assert want * (1 - 1e-6) - 1e-9 <= smooth.stability_margin <= want + 1e-9
    else:  # refused before or after the LP, never "optimal"
        assert sol.status is Status.INFEASIBLE
        assert smooth.status is Status.INFEASIBLE


def test_limit_breakpoint_inside_a_merged_group_keeps_both_limits() -> None:
    # Loop L = 10, one point on arc [2, 5), c = 2, p = 0.3; limits: v ∈ [0.5, 2] on [0, 7) and
    # v ∈ [1, 1] on [7, 10). No point refers to s = 7, so cells [5, 7) and [7, 10) merge into
    # one group whose time must lie in [2/2 + 3/1, 2/0.5 + 3/1] = [4, 7]; the optimum drives
    # fast outside the arc: τ = 3/0.5 = 6, T = 2/2 + 6 + 2/2 + 3/1 = 11,
    # B* = 2·6/11 − 0.3 = 0.790909..., and the speed on [7, 10) must stay exactly 1.
    a = arcs(10.0, [[(2.0, 5.0)]])
    r = RobotProblem(
        "a", a, np.array([2.0]), np.array([0.0, 7.0, 10.0]), np.array([0.5, 1.0]),
        np.array([2.0, 1.0]), basis="aligned",
    )
    pb = ControlProblem(np.array([0.3]), (r,))
    sol = solve(pb, then="none")  # the first stage alone
    assert sol.status is Status.OPTIMAL
    assert sol.stability_margin == pytest.approx(12 / 11 - 0.3, rel=1e-12)
    prof = sol.robots[0].profile
    assert prof.breakpoints.tolist() == [0.0, 2.0, 5.0, 7.0, 10.0]
    np.testing.assert_allclose(prof.speed, [2.0, 0.5, 2.0, 1.0])
    # With the default stages (on the full program, every cell its own column) the margin
    # stays within the 1e-6 gap and the speed on [7, 10) is still exactly its limit 1.
    smooth = solve(pb)
    assert smooth.status is Status.OPTIMAL
    assert smooth.stability_margin >= (12 / 11 - 0.3) * (1 - 1e-6) - 1e-12
    sp = smooth.robots[0].profile
    on_last = (sp.breakpoints[:-1] >= 7.0 - 1e-12)
    np.testing.assert_allclose(sp.speed[on_last], 1.0, rtol=1e-9)


def test_aligned_solve_at_scale_uses_short_rows_and_row_generation() -> None:
    # 600 points, each covered by one long arc (a third of the loop): Φ rows have one entry
    # per aligned cell under the arc (about 400); prefix rows have 2.
    rng = np.random.default_rng(0)
    n = 600
    start = rng.uniform(0, 30, n)
    a = arcs(30.0, [[(s, s + 10.0)] for s in start])
    pb = problem(rng.uniform(0.01, 0.05, n), [robot("a", a, 1.0, 0.2, 1.0, basis="aligned")])
    sol = solve(pb, row_generation=True)
    assert sol.status is Status.OPTIMAL
    assert sol.stats["rounds"] >= 2
    assert sol.stats["rows_used"] < n
    assert sol.lp_objective == pytest.approx(_classic(pb), abs=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_prefix_lp_on_rectangular_cells_equals_the_phi_row_lp(seed: int) -> None:
    # Large rectangular problems use the prefix rows too (arc ends inside cells: up to five
    # entries per arc); same optimum as the Φ rows.
    pb = random_instance(100 + seed, 60, 1 + seed % 3, max_arcs=2, p_scale=0.2)
    bases = [build_basis(r) for r in pb.robots]
    idx = np.flatnonzero(counted_points(pb))
    res = solve_prefix_margin_lp(pb, idx, bases, row_generation=True, initial_rows=6)
    assert res.status is Status.OPTIMAL
    assert res.margin == pytest.approx(_classic(pb), abs=1e-9)
