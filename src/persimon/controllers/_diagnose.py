"""What no controller can do: per point, the best a robot can give it alone (before any LP)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import Csr
from persimon.controllers._overlap import point_overlap
from persimon.controllers._problem import ControlProblem
from persimon.controllers._verify import counted_points

__all__ = ["best_alone", "diagnose_alone", "name_points"]

FloatArray = NDArray[np.float64]


def best_alone(problem: ControlProblem) -> tuple[FloatArray, FloatArray]:
    """Per robot and point, the best ``c τ/T`` a robot can give a point on its own.

    Slowest (``v_min``) on the point's arcs and fastest (``v_max``) elsewhere: this maximises
    ``τ/T`` for that one point, so ``Σ_r best − p <= 0`` proves that no controller at all can
    stabilise the point. Returns ``(best (n, N), max v_min over the point's arcs (n, N))``.
    """
    n, N = len(problem.robots), problem.n_points
    best = np.zeros((n, N))
    vmin_on = np.zeros((n, N))
    for k, r in enumerate(problem.robots):
        if r.v_min.size == 1:  # one limit piece: Φ is the covered length
            covered = np.bincount(
                np.repeat(np.arange(N), np.diff(np.asarray(r.arcs.indptr))),
                weights=np.asarray(r.arcs.end) - np.asarray(r.arcs.start),
                minlength=N,
            )
            nz = np.flatnonzero(covered)
            Phi = Csr.from_coo(nz, np.zeros(nz.size, dtype=np.intp), covered[nz], (N, 1))
        else:
            Phi = point_overlap(r.arcs, r.limit_breakpoints)  # (N, K) metres per limit piece
        lam = np.diff(r.limit_breakpoints)
        zero = r.v_min <= 0
        inv_min = 1.0 / np.where(zero, 1.0, r.v_min)
        tau = Phi @ np.where(zero, 0.0, inv_min)
        rest_t = (
            float(lam @ (1.0 / r.v_max))
            - Phi @ (1.0 / r.v_max)
            + float(np.asarray(problem.waiting)[k])
        )
        on_zero = (Phi @ zero.astype(float)) > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(tau + rest_t > 0, tau / (tau + rest_t), 0.0)
        ratio = np.where(on_zero, 1.0, ratio)
        best[k] = r.consumption * ratio
        # The largest v_min over the pieces a point's arcs touch (0 where none: v_min >= 0).
        np.maximum.at(vmin_on[k], Phi.row_ids(), r.v_min[Phi.indices])
    return best, vmin_on


def name_points(problem: ControlProblem, idx: NDArray[np.intp], limit: int = 5) -> str:
    names = ", ".join(problem.point_label(int(i)) for i in idx[:limit])
    more = f" and {idx.size - limit} more" if idx.size > limit else ""
    return names + more


def diagnose_alone(problem: ControlProblem) -> tuple[str, NDArray[np.intp]] | None:
    """Points no controller can stabilise, with the limit that binds; None if there are none."""
    p = problem.production
    best, vmin_on = best_alone(problem)
    total = best.sum(axis=0) - p
    mask = counted_points(problem)
    bad = np.flatnonzero(mask & (total <= 0))
    if bad.size == 0:
        return None
    bad = bad[np.argsort(total[bad])]
    i = int(bad[0])
    never = [
        int(j)
        for j in bad
        if all(np.diff(np.asarray(r.arcs.indptr))[j] == 0 for r in problem.robots)
    ]
    if never:
        msg = (
            f"{name_points(problem, np.asarray(never, dtype=np.intp))} "
            f"{'is' if len(never) == 1 else 'are'} never covered by any robot but "
            f"produce p > 0: no controller can keep the field bounded there; move a path "
            f"or enlarge a footprint"
        )
        return msg, bad
    k = int(np.argmax(vmin_on[:, i]))
    r = problem.robots[k]
    msg = (
        f"{name_points(problem, bad)} cannot be stabilised within the speed limits: even "
        f"with every robot at its v_min on the point's arcs and at v_max elsewhere, "
        f"Σ c τ/T − p = {total[i]:.6g} < 0 at {problem.point_label(i)}; the limit that "
        f"binds is robots[{r.index}].speed.min = {vmin_on[k, i]:.6g} m/s ({r.name}) "
        f"— lower it, raise the consumption, or add coverage"
    )
    return msg, bad
