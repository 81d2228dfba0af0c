"""Independent recomputation of what a controller achieves (no LP data is used here).

Everything below is computed from the arcs and the executed piecewise-constant profiles through
:meth:`SpeedProfile.time_to` only, so it checks the LP (its cells, Φ, Λ and the
Charnes–Cooper recovery) rather than repeating it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon.controllers._overlap import ArcsLike, arc_point_index
from persimon.controllers._problem import ControlProblem
from persimon.errors import InputError
from persimon.motion import SpeedProfile

__all__ = [
    "counted_points",
    "point_slack",
    "robot_tau",
    "stability_margin",
    "steady_state_peak",
    "waiting_array",
]

FloatArray = NDArray[np.float64]


def robot_tau(arcs: ArcsLike, profile: SpeedProfile) -> FloatArray:
    """``τ(q)``: seconds per lap that the footprint covers each point, shape (N,)."""
    start = np.asarray(arcs.start, dtype=np.float64)
    end = np.asarray(arcs.end, dtype=np.float64)
    per_arc = profile.time_to(end) - profile.time_to(start)
    out = np.bincount(arc_point_index(arcs), weights=per_arc, minlength=int(arcs.n_points))
    return np.asarray(out, dtype=np.float64)


def _as_problem(problem_or_scenario: Any) -> ControlProblem:
    if isinstance(problem_or_scenario, ControlProblem):
        return problem_or_scenario
    return ControlProblem.from_scenario(problem_or_scenario)


def _as_profiles(profiles: Any, n: int) -> list[SpeedProfile]:
    if hasattr(profiles, "robots"):  # a Solution
        profiles = [r.profile for r in profiles.robots]
    out = list(profiles)
    if len(out) != n:
        msg = f"need one speed profile per robot, {n} (got {len(out)})"
        raise InputError(msg)
    return out


def counted_points(problem_or_scenario: Any) -> NDArray[np.bool_]:
    """Points that count in the margin: ``p > 0`` or served (covered with ``c > 0``) by a robot.

    A point with zero production that no robot ever serves keeps a zero field forever and no
    controller can change it, so it is left out of the minimum (it would pin the margin at 0).
    """
    problem = _as_problem(problem_or_scenario)
    covered = np.zeros(problem.n_points, dtype=bool)
    for r in problem.robots:
        covered |= (np.diff(np.asarray(r.arcs.indptr)) > 0) & (np.asarray(r.consumption) > 0)
    return np.asarray((problem.production > 0) | covered)


def waiting_array(problem: ControlProblem, waiting_per_lap: Any) -> FloatArray:
    """``Δ_r`` (s) per robot from None, a sequence in robot order or a mapping by name."""
    n = len(problem.robots)
    if waiting_per_lap is None:
        return np.zeros(n)
    if isinstance(waiting_per_lap, Mapping):
        unknown = set(waiting_per_lap) - {r.name for r in problem.robots}
        if unknown:
            msg = f"waiting_per_lap names unknown robots {sorted(unknown)}"
            raise InputError(msg)
        out = np.array([float(waiting_per_lap.get(r.name, 0.0)) for r in problem.robots])
    else:
        out = np.asarray(waiting_per_lap, dtype=np.float64).ravel()
        if out.size != n:
            msg = f"waiting_per_lap needs one value per robot, {n} (got {out.size})"
            raise InputError(msg)
    if not np.all(np.isfinite(out) & (out >= 0)):
        msg = f"waiting_per_lap must be finite times >= 0 s (got {out.tolist()})"
        raise InputError(msg)
    return out


def point_slack(
    problem_or_scenario: Any, profiles: Sequence[SpeedProfile] | Any, waiting_per_lap: Any = None
) -> FloatArray:
    """Tolerable production error per point, ``Σ_r c_r τ_r / T_r − p`` (field units / s).

    Parameters
    ----------
    problem_or_scenario : ControlProblem or Scenario
    profiles : sequence of SpeedProfile (one per robot, in order) or a Solution
    waiting_per_lap : mapping name -> s, or sequence (n,), optional
        Worst-case stop time per lap ``Δ_r``: the period becomes ``T_r + Δ_r`` (theory §5;
        the footprint's extra coverage while waiting is not counted, so this is a bound).
        Default: the problem's own ``waiting`` (zeros unless set).

    Returns
    -------
    ndarray, shape (N,)
    """
    problem = _as_problem(problem_or_scenario)
    profs = _as_profiles(profiles, len(problem.robots))
    wait = (
        np.asarray(problem.waiting, dtype=np.float64)
        if waiting_per_lap is None
        else waiting_array(problem, waiting_per_lap)
    )
    total = np.zeros(problem.n_points)
    for r, prof, w in zip(problem.robots, profs, wait, strict=True):
        if abs(prof.length - r.length) > 1e-6 * r.length:
            msg = (
                f"robots[{r.index}] ({r.name}): profile length {prof.length:.9g} m does not "
                f"match the path length {r.length:.9g} m"
            )
            raise InputError(msg)
        total += r.consumption * robot_tau(r.arcs, prof) / (prof.period + w)
    return total - problem.production


def stability_margin(
    problem_or_scenario: Any, profiles: Sequence[SpeedProfile] | Any, waiting_per_lap: Any = None
) -> float:
    """``B = min_q (Σ_r c_r τ_r / T_r − p)`` over the counted points (theory §2).

    Positive means the field stays bounded for every initial field, phase and period; it is
    the largest uniform error in ``p`` the controllers tolerate. With ``waiting_per_lap`` the
    periods are ``T_r + Δ_r`` (see :func:`point_slack`).
    """
    problem = _as_problem(problem_or_scenario)
    slack = point_slack(problem, profiles, waiting_per_lap)
    mask = counted_points(problem)
    return float(np.min(slack[mask])) if mask.any() else float("inf")


def steady_state_peak(
    arcs: ArcsLike, consumption: FloatArray, production: FloatArray, profile: SpeedProfile
) -> FloatArray:
    """Exact peak of the smallest periodic field of ONE robot, per point, shape (N,).

    Event-by-event over two laps starting from ``Z = 0`` at the entry of the first arc: the
    field is linear between entries and exits and ``Z ← max(0, Z + rate·Δ)`` is exact over a
    stretch of constant rate. Starting from zero the field is never above the smallest
    periodic one, and after one lap every window of at most one lap that ends in the second
    lap has been seen, so the second lap is that periodic field (longer windows only add the
    non-positive net change per lap). Points whose net change per lap ``pT − cτ`` is positive
    have no steady state: ``inf``.
    """
    n = int(arcs.n_points)
    indptr = np.asarray(arcs.indptr, dtype=np.intp)
    m = np.diff(indptr)
    T = profile.period
    p = np.asarray(production, dtype=np.float64)
    c = np.asarray(consumption, dtype=np.float64)
    peak = np.where(p > 0, np.inf, 0.0)
    covered = m > 0
    if not covered.any():
        return peak
    start = np.asarray(arcs.start, dtype=np.float64)
    end = np.asarray(arcs.end, dtype=np.float64)
    t_in = profile.time_to(start)
    t_out = profile.time_to(end)
    mmax = int(m.max())
    owner = arc_point_index(arcs)
    local = np.arange(owner.size) - indptr[owner]
    dur_arc = np.zeros((n, mmax))
    dur_gap = np.zeros((n, mmax))
    dur_arc[owner, local] = t_out - t_in
    # Gap after arc i runs to the entry of arc i+1 (the first arc's entry one lap later).
    nxt = np.where(local + 1 < m[owner], np.arange(owner.size) + 1, indptr[owner])
    t_next = t_in[nxt] + np.where(local + 1 < m[owner], 0.0, T)
    dur_gap[owner, local] = np.maximum(t_next - t_out, 0.0)
    Z = np.zeros(n)
    best = np.zeros(n)
    for lap in range(2):
        for i in range(mmax):
            Z = np.maximum(0.0, Z + (p - c) * dur_arc[:, i])
            if lap == 1:
                best = np.maximum(best, Z)
            Z = Z + p * dur_gap[:, i]
            if lap == 1:
                best = np.maximum(best, Z)
    tau = dur_arc.sum(axis=1)
    stable = c * tau >= p * T * (1.0 - 1e-12)
    out = np.where(covered, np.where(stable, best, np.inf), peak)
    return np.asarray(out, dtype=np.float64)
