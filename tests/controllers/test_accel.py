"""Acceleration limits: the drivable plan (controllers/_accel.py) against independent oracles."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from persimon.controllers import ControlProblem, Status, load_solution, solve, write_solution
from persimon.controllers._verify import counted_points

from ._helpers import random_instance

# Two robots, 12 points, 8 cells each, v in [0.2, 1] m/s on a 10 m loop (see _helpers).
BASE = random_instance(3, 12, 2, p_scale=20.0)


def _limited(pb: ControlProblem, accel: float, decel: float | None = None) -> ControlProblem:
    d = accel if decel is None else decel
    robots = tuple(
        dataclasses.replace(r, max_accel=np.array([accel]), max_decel=np.array([d]))
        for r in pb.robots
    )
    return dataclasses.replace(pb, robots=robots)


def _dense_margin(pb: ControlProblem, sol_path: Path) -> float:
    """The margin from the written file by dense time sampling of the written trajectory.

    For each robot: the trajectory of its drivable motion over one lap, sampled every
    ``T / 400 000`` s with the knot formula ``s = s_k + v_k τ + a_k τ² / 2`` written here
    (not the library's inverse); ``τ(q)`` is the time the sample lies in the point's arcs.
    The sampling error is at most one step per arc end, ~1e-5 relative to ``τ / T``.
    """
    sol = load_solution(sol_path)
    from persimon.motion import Trajectory

    total = np.zeros(pb.n_points)
    for r, rs in zip(pb.robots, sol.robots, strict=True):
        T = rs.period
        tr = Trajectory.from_profile(rs.motion, 0.0, T)
        t = (np.arange(400_000) + 0.5) * (T / 400_000)
        k = np.searchsorted(tr.t, t, side="right") - 1
        tau_k = t - tr.t[k]
        s = np.mod(tr.s[k] + tr.v[k] * tau_k + 0.5 * tr.a[k] * tau_k**2, r.length)
        tau = np.zeros(pb.n_points)
        for q in range(pb.n_points):
            lo = r.arcs.indptr[q]
            hi = r.arcs.indptr[q + 1]
            inside = np.zeros(t.size, dtype=bool)
            for a, b in zip(r.arcs.start[lo:hi], r.arcs.end[lo:hi], strict=True):
                inside |= (np.mod(s - a, r.length) < (b - a)) if b - a < r.length else True
            tau[q] = inside.mean() * T
        total += r.consumption * tau / T
    mask = counted_points(pb)
    return float(np.min((total - pb.production)[mask]))


def test_margin_is_non_decreasing_in_max_accel() -> None:
    accels = [0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0]
    margins = [solve(_limited(BASE, a)).stability_margin for a in accels]
    # each solve is a verified local improvement; the sweep is monotone up to its tolerance
    assert all(m2 >= m1 - 1e-9 for m1, m2 in itertools.pairwise(margins)), margins
    unconstrained = solve(BASE).stability_margin
    assert margins[-1] <= unconstrained + 1e-9


def test_large_max_accel_converges_to_the_unconstrained_optimum() -> None:
    unconstrained = solve(BASE, then="none").stability_margin  # the optimum itself
    gaps = [unconstrained - solve(_limited(BASE, a)).stability_margin for a in (1e2, 1e4, 1e6)]
    # ramps of length v²/(2a): the loss shrinks like 1/a
    assert gaps[0] > gaps[1] > gaps[2] >= -1e-9
    assert abs(gaps[2]) < 1e-6


def test_tiny_max_accel_gives_a_near_constant_speed() -> None:
    # With a = 1e-4 m/s² the envelope can only rise by sqrt(2 a L) ~ 0.045 m/s per lap from
    # the slowest cell speed: the driven speed is almost constant.
    sol = solve(_limited(BASE, 1e-4))
    for r in sol.robots:
        v = r.motion.speed_at(np.linspace(0.0, r.path_length, 5001))
        assert (v.max() - v.min()) / v.mean() < 0.1
        assert r.motion.peak_accel <= 1e-4 * (1 + 1e-9)


def test_limits_are_respected_and_speed_is_continuous() -> None:
    sol = solve(_limited(BASE, 0.3, 0.6))
    assert sol.status is Status.OPTIMAL
    for r in sol.robots:
        m = r.motion
        assert m.peak_accel <= 0.3 * (1 + 1e-9)
        assert m.peak_decel <= 0.6 * (1 + 1e-9)
        # continuity: v² at the end of every piece equals v² at the start of the next
        np.testing.assert_allclose(m.e1, np.roll(m.e0, -1), rtol=1e-12)
        v = m.speed_at(np.linspace(0.0, r.path_length, 2001))
        assert np.all(v >= 0.2 * (1 - 1e-12))
        assert np.all(v <= 1.0 * (1 + 1e-12))
    st = sol.stats["acceleration"]
    assert st["value"] >= st["start_value"]  # only verified improvements are accepted


def test_written_margin_matches_dense_integration(tmp_path: Path) -> None:
    pb = _limited(BASE, 0.3)
    sol = solve(pb)
    path = write_solution(sol, tmp_path / "sol.json")
    dense = _dense_margin(pb, path)
    # 400 000 samples per lap: error <= 2 samples per arc end, c <= 3, <= 2 arcs, 2 robots
    assert dense == pytest.approx(sol.stability_margin, abs=3 * 2 * 2 * 2 * 2.5e-6)
    # and the file's figure, recomputed through the solution loader, is the same
    again = load_solution(path, pb)
    assert again.stability_margin == pytest.approx(sol.stability_margin, rel=1e-12)


def test_minmax_with_limits_keeps_the_peak_verified() -> None:
    one = random_instance(3, 10, 1, p_scale=10.0)
    free = solve(one, "minmax")
    lim = solve(_limited(one, 0.3), "minmax")
    assert lim.status is Status.OPTIMAL
    assert lim.predicted_max_field is not None
    assert free.predicted_max_field is not None
    # drivable plans are a subset of speed profiles: the peak can only be higher
    assert lim.predicted_max_field >= free.predicted_max_field * (1 - 1e-9)
    st = lim.stats["acceleration"]
    assert st["value"] <= st["start_value"] * (1 + 1e-12)


def test_no_drivable_plan_is_infeasible_not_an_error() -> None:
    # Alone this robot can stabilise every point, but braking at 0.3 m/s² costs too much:
    # the drivable margin stays < 0, which is exit 3 (infeasible), never a verification error.
    one = random_instance(5, 10, 1, p_scale=10.0)
    sol = solve(_limited(one, 0.3), "minmax")
    assert sol.status is Status.INFEASIBLE
    assert "acceleration" in sol.message
    assert sol.infeasible_points


def test_ramps_can_beat_the_cell_optimum() -> None:
    """Why "non-decreasing in max_accel" cannot hold together with the a -> inf limit.

    Two rounded rectangles (7 m x 3.6 m, corner radius 1 m, centres 4 m apart) crossing over a
    0.3 m grid with one hot spot, footprints 1.9 m, 30 cells each (the docs' example): a ramp
    is a speed no cell has, so at moderate limits the drivable margin beats the cell optimum
    of the same basis, then falls back to it as the ramps shrink (v^2 / 2a -> 0). The solver
    says so in ``stats["acceleration"]["above_cell_optimum"]``.
    """
    from persimon.scenario import scenario_from_dict

    def robot(name: str, cx: float) -> dict[str, object]:
        return {
            "name": name,
            "path": {"rounded_rectangle": {"center": [cx, 3.0], "width": 7.0, "height": 3.6,
                                           "corner_radius": 1.0}},
            "footprint": {"radius": 1.9}, "consumption": 2.0,
            "speed": {"min": 0.1, "max": 0.8}, "basis": {"kind": "rectangular", "count": 30},
        }

    doc = {
        "points": {"grid": {"polygon": [[0, 0], [12, 0], [12, 6], [0, 6]], "spacing": 0.3},
                   "production": {"base": 0.02,
                                  "bumps": [{"center": [3, 3], "sigma": 1.0, "amplitude": 0.2}]}},
        "robots": [robot("west", 4.0), robot("east", 8.0)],
    }
    pb = ControlProblem.from_scenario(scenario_from_dict(doc))
    cell = solve(pb, then="none").stability_margin
    mid = solve(_limited(pb, 1.0))
    far = solve(_limited(pb, 1e4))
    st = mid.stats["acceleration"]
    assert st["cell_optimum"] == pytest.approx(cell, rel=1e-6)
    assert mid.stability_margin > cell * (1 + 1e-4)  # measured 0.28894 vs 0.28688
    assert st["above_cell_optimum"] is True
    assert far.stability_margin == pytest.approx(cell, rel=1e-5)  # the limit still holds
    assert far.stability_margin < mid.stability_margin  # so the sweep is not monotone
