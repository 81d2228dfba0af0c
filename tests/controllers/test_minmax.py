"""The single-robot peak LP (theory §4.2): hand-derived optima, exact window rows, simulation."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.controllers import ControlProblem, RobotProblem, Status, solve
from persimon.errors import InputError
from persimon.geometry import ClosedPath, disk_coverage
from persimon.motion import SpeedProfile

from ._helpers import arcs, problem, robot


def test_single_arc_hand_derived_peak() -> None:
    # One arc [2, 5) of L = 10. For one arc the peak is p (T − τ) = p · (time in the gap)
    # = p · 7 · α_out, smallest at α_out = 1/v_max = 0.5: Z̄* = 0.3 · 7 · 0.5 = 1.05. The
    # stability row c τ ≥ (p + δ) T with δ = 0 reads 6 α_in ≥ 0.3 (3 α_in + 3.5), i.e.
    # α_in ≥ 0.206, inside the box [0.5, 2]: it does not bind.
    pb = problem(0.3, [robot("a", arcs(10.0, [[(2.0, 5.0)]]), 2.0, 0.5, 2.0, count=10)])
    sol = solve(pb, "minmax")
    assert sol.status is Status.OPTIMAL
    assert sol.predicted_max_field == pytest.approx(1.05, rel=1e-9)
    assert sol.lp_objective == pytest.approx(1.05, rel=1e-9)


def test_min_margin_is_enforced_and_too_large_is_infeasible() -> None:
    a = arcs(10.0, [[(2.0, 5.0)]])
    # δ = 0.8: 6 α_in ≥ 1.1 (3 α_in + 3.5) → α_in ≥ 3.85/2.7 = 1.426 (inside [0.5, 2]).
    sol = solve(problem(0.3, [robot("a", a, 2.0, 0.5, 2.0, count=10)]), "minmax", min_margin=0.8)
    assert sol.status is Status.OPTIMAL
    assert sol.stability_margin >= 0.8 - 1e-9
    assert sol.predicted_max_field == pytest.approx(1.05, rel=1e-9)
    # δ = 1: α_in ≥ 4.55/2.1 = 2.17 > 1/v_min = 2: no controller.
    bad = solve(problem(0.3, [robot("a", a, 2.0, 0.5, 2.0, count=10)]), "minmax", min_margin=1.0)
    assert bad.status is Status.INFEASIBLE
    assert "--min-margin" in bad.message
    # Alone, the best margin of the point is 2·6/(6 + 3.5) − 0.3 = 0.963 < 1: it is named.
    assert "even alone, points[0] (0, 0) cannot reach it (best 0.963158" in bad.message
    assert bad.infeasible_points == (0,)


def test_two_arcs_exact_windows_beat_the_single_arc_bound() -> None:
    # Speed fixed at 1 m/s (v_min = v_max), L = 10, arcs I1 = [0, 2), I2 = [5, 6), p = 0.5,
    # c = 3. Window rows (s, k): gap after I1: 0.5·3 = 1.5; gap after I2: 0.5·4 = 2.0;
    # end of I1 → start of I1: 0.5·8 − 3·1 = 1.0; end of I2 → start of I2: 0.5·9 − 3·2 = −1.5.
    # Peak 2.0; the bound p (T − τ) = 0.5·7 = 3.5 is far above.
    pb = problem(0.5, [robot("a", arcs(10.0, [[(0.0, 2.0), (5.0, 6.0)]]), 3.0, 1.0, 1.0, count=10)])
    sol = solve(pb, "minmax")
    assert sol.status is Status.OPTIMAL
    assert sol.predicted_max_field == pytest.approx(2.0, rel=1e-9)


def _fixed_step_peak(
    pb: ControlProblem, profile: SpeedProfile, z0: float, laps: int, steps_per_lap: int
) -> np.ndarray:
    """Brute force: fixed-step field from z0 for many laps; peak over the last lap."""
    r = pb.robots[0]
    T = profile.period
    dt = T / steps_per_lap
    t = (np.arange(steps_per_lap) + 0.5) * dt
    s = np.mod(profile.position_after(t, 0.0), r.length)
    cov = np.zeros((pb.n_points, steps_per_lap), dtype=bool)
    for i in range(pb.n_points):
        for a, e in r.arcs.arcs_of(i):
            cov[i] |= ((s >= a) & (s < e)) | ((s + r.length >= a) & (s + r.length < e))
    rate = pb.production[:, None] - r.consumption[:, None] * cov
    z = np.full(pb.n_points, z0)
    peak = np.zeros(pb.n_points)
    for lap in range(laps):
        for k in range(steps_per_lap):
            z = np.maximum(0.0, z + rate[:, k] * dt)
            if lap == laps - 1:
                peak = np.maximum(peak, z)
    return peak


def _bow_tie(xy: list[list[float]], radius: float = 0.4) -> ControlProblem:
    # A self-crossing path: the bow tie's diagonals cross at the origin, so points near it are
    # covered by two arcs per lap.
    path = ClosedPath.polyline([[-2.0, -1.0], [2.0, 1.0], [2.0, -1.0], [-2.0, 1.0]])
    pts = np.array(xy, dtype=float)
    cov = disk_coverage(path, radius, pts)
    n = pts.shape[0]
    r = RobotProblem(
        "tie",
        cov,
        np.full(n, 2.0),
        np.array([0.0, path.length]),
        np.array([0.2]),
        np.array([1.0]),
        basis="aligned",
        path=path,
    )
    return ControlProblem(np.full(n, 0.15), (r,), pts)


def test_self_crossing_path_peak_is_exact_and_below_the_bound() -> None:
    pb = _bow_tie([[0.0, 0.0], [0.2, 0.05]])
    assert pb.robots[0].arcs.counts().tolist() == [2, 2]
    sol = solve(pb, "minmax", min_margin=0.02)
    assert sol.status is Status.OPTIMAL
    prof = sol.robots[0].profile
    tau = pb.robots[0].arcs.tau(prof)
    bound = pb.production * (prof.period - tau)
    # With two arcs per lap the exact peak (the larger gap, roughly) is far below the
    # single-arc bound p (T − τ) (both gaps added).
    assert sol.predicted_max_field < 0.8 * float(np.max(bound))
    # Brute force from a large initial field: with δ > 0 the field forgets it (net change per
    # lap ≤ −δ T), so the last lap is the periodic orbit; fixed-step error is O(p dt).
    brute = _fixed_step_peak(pb, prof, z0=3.0, laps=60, steps_per_lap=4000)
    assert float(np.max(brute)) == pytest.approx(sol.predicted_max_field, abs=2e-3)


@pytest.mark.parametrize("basis", ["aligned", "rectangular", "bspline"])
def test_mixed_points_on_a_self_crossing_path_match_brute_force(basis: str) -> None:
    pb = _bow_tie([[0.0, 0.0], [0.2, 0.05], [1.9, 0.0], [-1.9, 0.0], [1.0, 0.5]])
    sol = solve(pb, "minmax", min_margin=0.02, basis=basis, count=10, degree=2)
    assert sol.status is Status.OPTIMAL
    brute = _fixed_step_peak(pb, sol.robots[0].profile, z0=3.0, laps=60, steps_per_lap=4000)
    assert float(np.max(brute)) == pytest.approx(sol.predicted_max_field, abs=2e-3)


def test_minmax_aligned_is_no_worse_than_rectangular() -> None:
    pb = _bow_tie([[0.0, 0.0], [0.2, 0.05], [1.9, 0.0], [1.0, 0.5]])
    rect = solve(pb, "minmax", basis="rectangular", count=12)
    aligned = solve(pb, "minmax")
    assert rect.status is aligned.status is Status.OPTIMAL
    assert aligned.predicted_max_field <= rect.predicted_max_field + 1e-9


def test_minmax_independent_refuses_several_robots() -> None:
    # Several robots need the synchronised schedule (the default there, theory §12).
    a = arcs(10.0, [[(2.0, 5.0)]])
    pb = problem(0.3, [robot("a", a, 2.0, 0.5, 2.0), robot("b", a, 2.0, 0.5, 2.0, index=1)])
    with pytest.raises(InputError, match="use --schedule synchronised or --objective margin"):
        solve(pb, "minmax", schedule="independent")


@pytest.mark.parametrize("backend", [False, True])
def test_minmax_backends_agree(backend: bool) -> None:
    # Contract shared by the full LP and row generation on a random one-robot instance.
    from persimon.controllers._minmax import solve_minmax_lp
    from persimon.controllers._verify import counted_points

    from ._helpers import random_instance

    pb = random_instance(2, 400, 1)  # margin 0.004 > δ = 0.001 (checked by solve below)
    r = pb.robots[0]
    from persimon.controllers import build_basis

    b = build_basis(r)
    phi = b.phi(r.arcs)
    mask = counted_points(pb)
    ref = solve_minmax_lp(r, b, phi, pb.production, mask, 0.001, row_generation=False)
    res = solve_minmax_lp(
        r, b, phi, pb.production, mask, 0.001, row_generation=backend, initial_rows=20
    )
    assert ref.status is res.status is Status.OPTIMAL
    assert res.peak == pytest.approx(ref.peak, rel=1e-7)
    if backend:
        assert res.rows < res.rows_total
    sol = solve(pb, "minmax", min_margin=0.001, row_generation=backend)
    assert sol.status is Status.OPTIMAL
    assert sol.stats["stages"][0]["objective"] == pytest.approx(ref.peak, rel=1e-7)
    # Later stages may give back the optimality gap (1e-6 relative) plus HiGHS's primal
    # tolerance on the kept row (1e-7 in rows scaled by max c ≈ 3: 3e-7 absolute here).
    assert ref.peak * (1 - 1e-7) <= sol.predicted_max_field <= ref.peak * (1 + 1e-6) + 3.1e-7
