"""Small hand-built instances shared by the controller tests."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from persimon.controllers import ControlProblem, RobotProblem
from persimon.geometry import CoverageArcs


def arcs(length: float, per_point: Sequence[Sequence[tuple[float, float]]]) -> CoverageArcs:
    """CoverageArcs from a list (per point) of ``(start, end)`` arcs."""
    counts = [len(a) for a in per_point]
    indptr = np.concatenate(([0], np.cumsum(counts))).astype(int)
    flat = [x for a in per_point for x in a]
    start = np.array([s for s, _ in flat], dtype=float)
    end = np.array([e for _, e in flat], dtype=float)
    return CoverageArcs(length, len(per_point), indptr, start, end)


def robot(
    name: str, a: CoverageArcs, c: float | Sequence[float], vmin: float, vmax: float, **kw: object
) -> RobotProblem:
    cons = np.broadcast_to(np.asarray(c, dtype=float), (a.n_points,)).copy()
    return RobotProblem.constant_limits(name, a, cons, vmin, vmax, **kw)  # type: ignore[arg-type]


def problem(p: float | Sequence[float], robots: Sequence[RobotProblem]) -> ControlProblem:
    n = robots[0].arcs.n_points
    prod = np.broadcast_to(np.asarray(p, dtype=float), (n,)).copy()
    xy = np.column_stack((np.arange(n, dtype=float), np.zeros(n)))
    return ControlProblem(prod, tuple(robots), xy)


def random_instance(
    seed: int,
    n_points: int,
    n_robots: int,
    length: float = 10.0,
    max_arcs: int = 2,
    p_scale: float = 1.0,
) -> ControlProblem:
    """Random arcs (possibly wrapping), consumption and production (scaled by p_scale)."""
    rng = np.random.default_rng(seed)
    robots = []
    covered = np.zeros(n_points, dtype=bool)
    for r in range(n_robots):
        per_point = []
        for _ in range(n_points):
            m = int(rng.integers(0, max_arcs + 1))
            cuts = np.sort(rng.uniform(0, length, 2 * m))
            per_point.append(
                [
                    (float(cuts[2 * k]), float(cuts[2 * k + 1]))
                    for k in range(m)
                    if cuts[2 * k + 1] > cuts[2 * k]
                ]
            )
        # One wrap-around arc on a point with no arcs yet.
        for i, a in enumerate(per_point):
            if not a:
                per_point[i] = [(length - 0.5, length + 0.3 + 0.1 * r)]
                break
        ar = arcs(length, per_point)
        covered |= ar.counts() > 0
        robots.append(
            robot(f"r{r}", ar, rng.uniform(1.0, 3.0, n_points), 0.2, 1.0, count=8, index=r)
        )
    p = np.where(covered, p_scale * rng.uniform(0.001, 0.02, n_points), 0.0)
    return problem(p, robots)
