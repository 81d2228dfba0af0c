"""The margin LP (theory §4.1) against hand-derived optima, brute force and the team case."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
import scipy.sparse as sps
from hypothesis import given, settings
from hypothesis import strategies as st

from persimon.controllers import Status, build_basis, solve, stability_margin
from persimon.controllers._margin import dedupe_rows, solve_margin_lp
from persimon.controllers._verify import counted_points

from ._helpers import arcs, problem, random_instance, robot


def test_single_arc_hand_derived_optimum() -> None:
    # One point covered by one arc [2, 5) (ℓ = 3) of a loop of L = 10, cells of 1 m aligned to
    # the arc. B = c τ/T − p with τ/T = ℓ α_in / (ℓ α_in + (L − ℓ) α_out), increasing in α_in
    # and decreasing in α_out, so α_in = 1/v_min = 2, α_out = 1/v_max = 0.5:
    # τ = 6, T = 6 + 7·0.5 = 9.5, B* = 2·6/9.5 − 0.3 = 0.963157894736842...
    pb = problem(0.3, [robot("a", arcs(10.0, [[(2.0, 5.0)]]), 2.0, 0.5, 2.0, count=10)])
    sol = solve(pb, then="none")  # the LP vertex itself; stages: test_stages.py
    assert sol.status is Status.OPTIMAL
    assert sol.stability_margin == pytest.approx(2 * 6 / 9.5 - 0.3, rel=1e-9)
    prof = sol.robots[0].profile
    np.testing.assert_allclose(prof.speed, [2, 2, 0.5, 0.5, 0.5, 2, 2, 2, 2, 2])
    assert sol.robots[0].period == pytest.approx(9.5)
    # constant max speed: τ/T = 3/10 → 2·0.3 − 0.3 = 0.3
    assert sol.constant_speed is not None
    assert sol.constant_speed.stability_margin == pytest.approx(0.3)
    assert sol.binding.tolist() == [0]


def test_misaligned_cells_fall_short_and_aligned_cells_recover_the_optimum() -> None:
    # Arc [2.5, 5) with 1 m cells: cell [2, 3) is half inside. The aligned basis cuts at 2.5
    # and recovers B* = c (2.5/v_min)/(2.5/v_min + 7.5/v_max) − p = 2·5/(5 + 3.75) − 0.3.
    a = arcs(10.0, [[(2.5, 5.0)]])
    best = 2 * 5 / (5 + 3.75) - 0.3
    rect = solve(problem(0.3, [robot("a", a, 2.0, 0.5, 2.0, count=10)]))
    aligned = solve(problem(0.3, [robot("a", a, 2.0, 0.5, 2.0, basis="aligned")]), then="none")
    assert aligned.stability_margin == pytest.approx(best, rel=1e-9)
    assert rect.stability_margin < best - 1e-3
    assert aligned.robots[0].profile.breakpoints.tolist() == [0.0, 2.5, 5.0, 10.0]


def _brute_force_margin(pb, grid: int) -> float:
    """max over a grid of slowness values per cell of min_q Σ c τ/T − p (no LP at all)."""
    per_robot = []
    for r in pb.robots:
        b = build_basis(r)
        axes = [np.linspace(lo, hi, grid) for lo, hi in zip(b.lower, b.upper, strict=True)]
        alphas = np.array(list(itertools.product(*axes)))  # (G, J)
        # Φ by direct clipping of each arc against each cell (independent of the LP code).
        phi = np.zeros((pb.n_points, b.size))
        for i in range(pb.n_points):
            for s, e in r.arcs.arcs_of(i):
                for k in (-1, 0, 1):
                    lo_c = np.maximum(s, b.knots[:-1] + k * r.length)
                    hi_c = np.minimum(e, b.knots[1:] + k * r.length)
                    phi[i] += np.maximum(hi_c - lo_c, 0)
        ratio = (alphas @ phi.T) / (alphas @ b.Lambda)[:, None]  # (G, N)
        per_robot.append(r.consumption[None, :] * ratio)
    if len(per_robot) == 1:
        return float(np.max(np.min(per_robot[0] - pb.production, axis=1)))
    x1, x2 = per_robot  # every pair of grid controllers, by broadcasting
    total = x1[:, None, :] + x2[None, :, :] - pb.production
    return float(np.max(np.min(total, axis=2)))


def test_one_robot_matches_brute_force_grid() -> None:
    a = arcs(6.0, [[(0.5, 1.7)], [(1.0, 4.2)], [(3.9, 6.4)]])
    pb = problem([0.2, 0.3, 0.25], [robot("a", a, [1.0, 1.2, 0.9], 0.4, 1.5, count=3)])
    sol = solve(pb)
    brute = _brute_force_margin(pb, grid=61)
    assert sol.status is Status.OPTIMAL
    # The grid is a subset of the LP's feasible set: the LP can only be better, and not by
    # more than the grid spacing allows.
    assert sol.stability_margin >= brute - 1e-9
    assert sol.stability_margin - brute < 5e-3


def test_two_robots_match_brute_force_grid() -> None:
    a1 = arcs(4.0, [[(0.2, 1.5)], [(2.0, 3.0)], []])
    a2 = arcs(5.0, [[], [(0.0, 2.0)], [(3.0, 4.5)]])
    pb = problem(
        [0.3, 0.5, 0.2],
        [robot("a", a1, 1.0, 0.3, 1.0, count=2), robot("b", a2, 1.5, 0.5, 1.2, count=2, index=1)],
    )
    sol = solve(pb, then="none")
    brute = _brute_force_margin(pb, grid=41)
    assert sol.status is Status.OPTIMAL
    assert sol.stability_margin >= brute - 1e-9
    assert sol.stability_margin - brute < 5e-3


def _team() -> tuple:
    # A covers q1 on [0, 4) and q2 on [5, 6); B the other way round. c = 1, p = 0.55,
    # v in [0.5, 1]. Alone, the best A can give q2 is slow on [5, 6), fast elsewhere:
    # τ/T = 2 / (2 + 9) = 0.18 < 0.55, so neither robot alone can stabilise both points. As a
    # team, A slow on [0, 4): q1 gets 8/14 from A and at least 1/14 from B: 0.643 > 0.55.
    a = arcs(10.0, [[(0.0, 4.0)], [(5.0, 6.0)]])
    b = arcs(10.0, [[(5.0, 6.0)], [(0.0, 4.0)]])
    ra = robot("A", a, 1.0, 0.5, 1.0, basis="aligned")
    rb = robot("B", b, 1.0, 0.5, 1.0, basis="aligned", index=1)
    return ra, rb


def test_team_is_stable_although_no_robot_is_stable_alone() -> None:
    ra, rb = _team()
    for alone in (ra, rb):
        sol = solve(problem(0.55, [alone]))
        assert sol.status is Status.INFEASIBLE
        assert "cannot be stabilised" in sol.message
    team = solve(problem(0.55, [ra, rb]), then="none")
    assert team.status is Status.OPTIMAL
    # Hand derivation: the problem is symmetric (swap A and B and the points) and the LP is
    # convex in (y, t), so a symmetric optimum exists. With equal profiles each point gets
    # (τ on [0, 4) + τ on [5, 6)) / T = (covered time) / T, largest when slow on the 5 covered
    # metres (10 s) and fast on the other 5 (5 s): 10/15, so B* = 2/3 − 0.55.
    assert team.stability_margin == pytest.approx(2 / 3 - 0.55, rel=1e-9)
    # Independent recomputation through the public function.
    assert stability_margin(problem(0.55, [ra, rb]), team.profiles) == pytest.approx(
        team.stability_margin
    )


def _system(seed: int, n: int):
    pb = random_instance(seed, n, 3)
    mask = counted_points(pb)
    bases = [build_basis(r) for r in pb.robots]
    G = sps.csr_array(
        sps.hstack(
            [
                sps.diags_array(r.consumption) @ b.phi(r.arcs).to_scipy()
                for r, b in zip(pb.robots, bases, strict=True)
            ]
        )
    )
    return pb, G[mask], pb.production[mask], bases


@pytest.mark.parametrize("backend", ["full", "row_generation"])
class TestMarginBackends:
    """Contract shared by the full LP and row generation: same optimum, verified speeds."""

    def _solve(self, backend: str, G, p, bases):
        return solve_margin_lp(
            G, p, bases, row_generation=backend == "row_generation", initial_rows=40
        )

    def test_same_optimum_as_reference(self, backend: str) -> None:
        pb, G, p, bases = _system(7, 800)
        ref = solve_margin_lp(G, p, bases, row_generation=False)
        assert ref.margin > 0
        res = self._solve(backend, G, p, bases)
        assert res.status is Status.OPTIMAL
        assert res.margin == pytest.approx(ref.margin, rel=1e-7, abs=1e-10)
        profiles = [b.render(a) for b, a in zip(bases, res.coefficients, strict=True)]
        assert stability_margin(pb, profiles) == pytest.approx(res.margin, rel=1e-7, abs=1e-10)
        if backend == "row_generation":
            assert res.rows_used < res.rows_total

    def test_duplicate_points_do_not_change_the_optimum(self, backend: str) -> None:
        _, G, p, bases = _system(3, 300)
        G2 = sps.csr_array(sps.vstack([G, G, G]))
        p2 = np.concatenate((p, p * 0.5, p))
        a = self._solve(backend, G, p, bases)
        b = self._solve(backend, G2, p2, bases)
        assert b.rows_total == a.rows_total  # the copies collapse onto the originals
        assert b.margin == pytest.approx(a.margin, rel=1e-9)


def test_dedupe_keeps_the_dominating_production() -> None:
    G = sps.csr_array(np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 2.0], [0.0, 0.0]]))
    Gd, pd, inv = dedupe_rows(G, np.array([0.1, 0.3, 0.2, 0.0]))
    assert Gd.shape[0] == 3
    assert inv[0] == inv[1]
    assert pd[inv[0]] == 0.3
    for i in range(4):  # every point maps to a row identical to its own
        np.testing.assert_array_equal(Gd.take_rows([inv[i]]).toarray(), G[[i]].toarray())
    # All rows distinct: the matrix comes back as it is.
    G3 = sps.csr_array(np.eye(3))
    Gd3, _, inv3 = dedupe_rows(G3, np.array([0.1, 0.2, 0.3]))
    assert Gd3.shape == (3, 3)
    assert inv3.tolist() == [0, 1, 2]


def test_dedupe_never_merges_distinct_rows_whose_projections_coincide(monkeypatch) -> None:
    # With the all-ones direction every row projects onto its sum: [1, 2, 0], [2, 1, 0] and
    # [0, 1, 2] collide on the key (3, nnz 2) but are different constraints; only exact
    # copies may merge (merging distinct rows would drop a constraint).
    import persimon.controllers._margin as margin

    monkeypatch.setattr(margin, "_projection_weights", lambda n: np.ones(n))
    G = sps.csr_array(np.array([[1.0, 2.0, 0.0], [1.0, 2.0, 0.0], [2.0, 1.0, 0.0],
                                [0.0, 1.0, 2.0]]))
    Gd, pd, inv = dedupe_rows(G, np.array([0.1, 0.3, 0.2, 0.4]))
    assert Gd.shape[0] == 3
    assert inv[0] == inv[1]
    assert len({inv[0], inv[2], inv[3]}) == 3
    assert pd[inv[0]] == 0.3
    for i in range(4):
        np.testing.assert_array_equal(Gd.take_rows([inv[i]]).toarray(), G[[i]].toarray())
    # A copy that the sort leaves behind a colliding row is kept apart rather than merged
    # wrongly: every point still maps to its own row.
    H = sps.csr_array(np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [1.0, 2.0, 0.0]]))
    Hd, _, inv_h = dedupe_rows(H, np.array([0.1, 0.2, 0.3]))
    for i in range(3):
        np.testing.assert_array_equal(Hd.take_rows([inv_h[i]]).toarray(), H[[i]].toarray())


def test_waiting_per_lap_hand_derived() -> None:
    # Same instance as the single-arc test, with a worst-case stop of Δ = 0.5 s per lap
    # (theory §5): τ/(T + Δ) is still increasing in α_in and decreasing in α_out, so the
    # optimum keeps v_min on the arc and v_max elsewhere: B* = 2·6/(9.5 + 0.5) − 0.3 = 0.9.
    pb = problem(0.3, [robot("a", arcs(10.0, [[(2.0, 5.0)]]), 2.0, 0.5, 2.0, count=10)])
    sol = solve(pb, waiting_per_lap={"a": 0.5}, then="none")
    assert sol.status is Status.OPTIMAL
    assert sol.stability_margin == pytest.approx(0.9, rel=1e-9)
    assert sol.stats["nominal_margin"] == pytest.approx(2 * 6 / 9.5 - 0.3, rel=1e-9)
    assert stability_margin(pb, sol, waiting_per_lap=[0.5]) == pytest.approx(0.9, rel=1e-9)
    with pytest.raises(ValueError, match="margin objective only"):
        solve(pb, "minmax", waiting_per_lap=[0.5])


def test_aligned_optimum_beats_random_controllers() -> None:
    # Theory §3: on aligned cells the LP is optimal over ALL position-dependent controllers.
    # Oracle: random piecewise-constant controllers on their own random breakpoints, within
    # the limits, scored by the public recomputation; none may beat the aligned optimum.
    from persimon.motion import SpeedProfile

    pb = random_instance(21, 12, 2)
    aligned = [dataclasses.replace(r, basis="aligned") for r in pb.robots]
    pb = dataclasses.replace(pb, robots=tuple(aligned))
    best = solve(pb)
    assert best.status is Status.OPTIMAL
    rng = np.random.default_rng(0)
    for _ in range(300):
        profiles = []
        for r in pb.robots:
            k = int(rng.integers(1, 30))
            b = np.concatenate(([0.0], np.sort(rng.uniform(0, r.length, k)), [r.length]))
            b = np.unique(b)
            if rng.uniform() < 0.5:  # bang-bang controllers are the strongest adversaries
                v = rng.choice([r.v_min[0], r.v_max[0]], b.size - 1)
            else:
                v = rng.uniform(r.v_min[0], r.v_max[0], b.size - 1)
            profiles.append(SpeedProfile(b, v))
        assert stability_margin(pb, profiles) <= best.stability_margin + 1e-12


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 10_000), n_robots=st.integers(1, 3))
def test_invariants_on_random_instances(seed: int, n_robots: int) -> None:
    # Whatever the instance: the optimum never loses to constant maximum speed, the speeds
    # stay inside the limits, and row generation finds the same optimum as the full LP.
    pb = random_instance(seed, 400, n_robots, p_scale=0.3)  # 400 rows > 250 initial rows
    full = solve(pb, row_generation=False)
    rowgen = solve(pb, row_generation=True)
    assert full.status in (Status.OPTIMAL, Status.INFEASIBLE)
    assert rowgen.status is full.status
    if full.status is Status.OPTIMAL:
        assert rowgen.stats["rows_used"] <= full.stats["rows_used"]
    assert rowgen.stability_margin == pytest.approx(full.stability_margin, rel=1e-7, abs=1e-10)
    assert full.constant_speed is not None
    assert full.stability_margin >= full.constant_speed.stability_margin - 1e-12
    for rs, r in zip(full.robots, pb.robots, strict=True):
        assert np.all(rs.profile.speed >= r.v_min[0] * (1 - 1e-12))
        assert np.all(rs.profile.speed <= r.v_max[0] * (1 + 1e-12))


def test_zero_consumption_at_a_point_is_a_robot_that_does_not_serve_it() -> None:
    # The scenario file allows c(q) = 0 (a robot whose sensor ignores that point); solve used
    # to refuse it ("consumption[1] must be > 0"). Oracle: a point with p = 0 that the robot
    # does not serve cannot matter, so the margin equals that of the scenario without it.
    from persimon.controllers import Status, solve
    from persimon.scenario import scenario_from_dict

    def doc(xy: list[list[float]], c: list[float], p: list[float]) -> dict:
        return {
            "points": {"xy": xy, "production": p},
            "robots": [{
                "name": "r1", "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},
                "footprint": {"radius": 0.8}, "consumption": c,
                "speed": {"min": 0.2, "max": 1.0},
                "basis": {"kind": "rectangular", "count": 16},
            }],
        }

    with_zero = scenario_from_dict(doc([[2, 0.3], [0.3, 2]], [2.0, 0.0], [0.1, 0.0]))
    without = scenario_from_dict(doc([[2, 0.3]], [2.0], [0.1]))
    a, b = solve(with_zero), solve(without)
    assert a.status is Status.OPTIMAL
    assert b.status is Status.OPTIMAL
    assert a.stability_margin == pytest.approx(b.stability_margin, rel=1e-9)
    assert a.stability_margin > 0


def test_dedupe_merges_every_copy_of_translated_difference_rows() -> None:
    # Prefix-time rows are differences of prefix columns, `c (e_b − e_a)`, the same shape
    # shifted along the loop. A direction linear in the column index (a Weyl sequence) gives
    # such rows projections equal up to rounding, so distinct rows collided and sorted between
    # copies, which then stayed apart (round 7 kept 399 rows of the hall scenario's 394
    # distinct ones). Every copy must merge: the distinct rows come back exactly once each.
    rng = np.random.default_rng(3)
    n_col, rows, cols, vals = 600, [], [], []
    shapes = [(a, a + k, c) for a in range(0, 560, 3) for k, c in ((1, 1.0), (7, 2.5))]
    picks = rng.integers(0, len(shapes), 3 * len(shapes))
    for r, s in enumerate(picks):
        a, b, c = shapes[s]
        rows += [r, r]
        cols += [a, b]
        vals += [-c, c]
    G = sps.csr_array((vals, (rows, cols)), shape=(len(picks), n_col))
    p = rng.uniform(0.0, 1.0, len(picks))
    Gd, pd, inv = dedupe_rows(G, p)
    assert Gd.shape[0] == len(set(picks.tolist()))
    for g in range(Gd.shape[0]):  # each group keeps the largest production of its copies
        assert pd[g] == p[inv == g].max()
    for i in range(len(picks)):
        np.testing.assert_array_equal(Gd.take_rows([inv[i]]).toarray(), G[[i]].toarray())
