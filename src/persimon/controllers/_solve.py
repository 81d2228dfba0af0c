"""``solve``: validate in, solve behind the HiGHS seam, verify out."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from persimon.controllers._basis import Basis, build_basis, quadrature_cell_times
from persimon.controllers._highs import Status
from persimon.controllers._margin import solve_margin_lp
from persimon.controllers._minmax import solve_minmax_lp
from persimon.controllers._overlap import point_overlap
from persimon.controllers._problem import ControlProblem, RobotProblem
from persimon.controllers._solution import ConstantSpeedComparison, RobotSolution, Solution
from persimon.controllers._verify import (
    counted_points,
    point_slack,
    steady_state_peak,
    waiting_array,
)
from persimon.errors import InputError
from persimon.motion import SpeedProfile

__all__ = ["OBJECTIVES", "best_alone", "solve"]

FloatArray = NDArray[np.float64]
OBJECTIVES = ("margin", "minmax")

#: Verification tolerance: relative to the figure, plus this times the scale of p and c.
REL_TOL = 1e-6
ABS_TOL = 1e-9


def _with_basis(
    problem: ControlProblem, basis: str | None, count: int | None, degree: int | None
) -> ControlProblem:
    if basis is None and count is None and degree is None:
        return problem
    robots = tuple(
        dataclasses.replace(
            r,
            basis=r.basis if basis is None else basis,
            count=r.count if count is None else count,
            degree=r.degree if degree is None else degree,
        )
        for r in problem.robots
    )
    return dataclasses.replace(problem, robots=robots)


def _point_rows(
    problem: ControlProblem, phis: list[sps.csr_array], idx: NDArray[np.intp]
) -> sps.csr_array:
    """``[c_1 Φ_1, ..., c_n Φ_n]`` restricted to the points ``idx``."""
    every = idx.size == problem.n_points
    blocks = []
    for r, ph in zip(problem.robots, phis, strict=True):
        sub = sps.csr_array(ph if every else ph[idx])
        c = r.consumption if every else r.consumption[idx]
        # Row scaling in place of a diagonal product: one multiply per non-zero.
        sub.data = sub.data * np.repeat(c, np.diff(sub.indptr))
        blocks.append(sub)
    return sps.csr_array(sps.hstack(blocks, format="csr"))


def _max_speed_profile(r: RobotProblem) -> SpeedProfile:
    return SpeedProfile(r.limit_breakpoints, r.v_max)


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
            Phi = sps.csr_array(
                np.bincount(
                    np.repeat(np.arange(N), np.diff(np.asarray(r.arcs.indptr))),
                    weights=np.asarray(r.arcs.end) - np.asarray(r.arcs.start),
                    minlength=N,
                )[:, None]
            )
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
        pat = sps.csr_array(Phi)
        pat.data = r.v_min[pat.indices]
        vmin_on[k] = pat.max(axis=1).toarray().ravel() if pat.nnz else 0.0
    return best, vmin_on


def _name_points(problem: ControlProblem, idx: NDArray[np.intp], limit: int = 5) -> str:
    names = ", ".join(problem.point_label(int(i)) for i in idx[:limit])
    more = f" and {idx.size - limit} more" if idx.size > limit else ""
    return names + more


def _diagnose_alone(problem: ControlProblem) -> tuple[str, NDArray[np.intp]] | None:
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
            f"{_name_points(problem, np.asarray(never, dtype=np.intp))} "
            f"{'is' if len(never) == 1 else 'are'} never covered by any robot but "
            f"produce p > 0: no controller can keep the field bounded there; move a path "
            f"or enlarge a footprint"
        )
        return msg, bad
    k = int(np.argmax(vmin_on[:, i]))
    r = problem.robots[k]
    msg = (
        f"{_name_points(problem, bad)} cannot be stabilised within the speed limits: even "
        f"with every robot at its v_min on the point's arcs and at v_max elsewhere, "
        f"Σ c τ/T − p = {total[i]:.6g} < 0 at {problem.point_label(i)}; the limit that "
        f"binds is robots[{r.index}].speed.min = {vmin_on[k, i]:.6g} m/s ({r.name}) "
        f"— lower it, raise the consumption, or add coverage"
    )
    return msg, bad


def _verify_tolerance(problem: ControlProblem, value: float) -> float:
    scale = max(
        float(np.max(problem.production, initial=0.0)),
        max(float(np.max(r.consumption)) for r in problem.robots),
    )
    return REL_TOL * abs(value) + ABS_TOL * scale + REL_TOL * 1e-3 * scale


def solve(
    problem: ControlProblem | Any,
    objective: str = "margin",
    *,
    min_margin: float = 0.0,
    basis: str | None = None,
    count: int | None = None,
    degree: int | None = None,
    row_generation: bool | None = None,
    waiting_per_lap: Any = None,
) -> Solution:
    """Optimal speed controllers for a :class:`ControlProblem` or a Scenario (theory §4).

    Parameters
    ----------
    problem : ControlProblem or Scenario
    objective : {"margin", "minmax"}
        ``margin``: maximise the stability margin, any number of robots (§4.1).
        ``minmax``: minimise the steady-state peak field of ONE robot (§4.2), keeping the
        margin at least ``min_margin``.
    min_margin : float
        ``δ >= 0`` (field units / s), minmax only.
    basis, count, degree : optional
        Override every robot's basis settings.
    row_generation : bool, optional
        Force (or forbid) row generation; automatic by default.
    waiting_per_lap : mapping robot name -> s, or sequence (n,), optional
        Margin objective: worst-case stop time per lap ``Δ_r`` (collision avoidance, theory
        §5). The LP then maximises the margin guaranteed with laps of up to ``T_r + Δ_r``
        (``Σ_j Λ_rj y_rj + Δ_r t_r = 1``), and ``stability_margin`` and ``slack`` are that
        guaranteed figure (``stats["nominal_margin"]`` holds the margin without waiting).

    Returns
    -------
    Solution
        ``status`` is ``OPTIMAL`` only if HiGHS solved the LP and the margin (and for minmax
        the peak) recomputed from the returned speeds agrees with the LP; ``INFEASIBLE`` with a
        diagnosis in ``message`` when no controller in the limits stabilises every point;
        ``ERROR`` when the recomputation refutes the LP.

    Raises
    ------
    InputError
        Invalid options (unknown objective, minmax with several robots, ``v_min = 0`` with
        the margin objective, negative ``min_margin``).
    """
    t0 = time.perf_counter()
    if objective not in OBJECTIVES:
        msg = f"--objective must be one of {', '.join(OBJECTIVES)} (got {objective!r})"
        raise InputError(msg)
    if not (np.isfinite(min_margin) and min_margin >= 0):
        msg = f"--min-margin must be a number >= 0 field units/s (got {min_margin})"
        raise InputError(msg)
    if objective == "margin" and min_margin > 0:
        # The margin objective already maximises the margin; a floor there was silently ignored.
        msg = (
            f"--min-margin {min_margin:g} applies to --objective minmax only; the margin "
            "objective maximises the margin (check stability_margin in the result instead)"
        )
        raise InputError(msg)
    if not isinstance(problem, ControlProblem):
        problem = ControlProblem.from_scenario(problem, basis=basis, count=count, degree=degree)
    else:
        problem = _with_basis(problem, basis, count, degree)
    if waiting_per_lap is not None:
        problem = dataclasses.replace(problem, waiting=waiting_array(problem, waiting_per_lap))
    n = len(problem.robots)
    if objective == "minmax" and np.any(np.asarray(problem.waiting) > 0):
        msg = (
            "waiting_per_lap applies to the margin objective only (a waiting robot's field is "
            "not periodic); use --objective margin"
        )
        raise InputError(msg)
    if objective == "minmax" and n != 1:
        msg = (
            f"--objective minmax handles exactly one robot (got {n}): with several robots "
            f"the field is not periodic and has no exact peak LP; use --objective margin"
        )
        raise InputError(msg)
    if objective == "margin":
        for r in problem.robots:
            if np.any(r.v_min <= 0):
                j = int(np.flatnonzero(r.v_min <= 0)[0])
                msg = (
                    f"robots[{r.index}].speed.min must be > 0 m/s for the margin objective "
                    f"(got {r.v_min[j]:g} on piece {j}): with a zero minimum speed the "
                    f"margin LP lets the period grow without bound (stopping on a point "
                    f"forever); give a positive minimum speed"
                )
                raise InputError(msg)

    constant = _constant_comparison(problem)
    diag = _diagnose_alone(problem)
    if diag is not None:
        profiles = [_max_speed_profile(r) for r in problem.robots]
        return _result(
            problem,
            objective,
            Status.INFEASIBLE,
            profiles,
            None,
            diag[0],
            diag[1],
            float("nan"),
            min_margin,
            constant,
            {},
            None,
        )

    bases = [build_basis(r) for r in problem.robots]
    t_build = time.perf_counter()
    phis = [b.phi(r.arcs) for b, r in zip(bases, problem.robots, strict=True)]
    mask = counted_points(problem)
    idx = np.flatnonzero(mask)
    stats: dict[str, Any] = {"basis_sizes": [b.size for b in bases]}
    infeasible = np.zeros(0, dtype=np.intp)
    if objective == "margin":
        G = _point_rows(problem, phis, idx)
        t_lp = time.perf_counter()
        res = solve_margin_lp(
            G,
            problem.production[idx],
            bases,
            row_generation=row_generation,
            waiting=np.asarray(problem.waiting),
        )
        stats.update(
            rows_used=res.rows_used,
            rows_distinct=res.rows_total,
            rounds=res.rounds,
            iterations=res.iterations,
            lp_seconds=res.seconds,
            build_seconds=t_lp - t_build,
        )
        status, text, coefs, lp_value = res.status, res.message, res.coefficients, res.margin
    else:
        r = problem.robots[0]
        t_lp = time.perf_counter()
        mres = solve_minmax_lp(
            r,
            bases[0],
            phis[0],
            problem.production,
            mask,
            min_margin,
            row_generation=row_generation,
        )
        stats.update(
            rows_used=mres.rows,
            rows_distinct=mres.rows_total,
            rounds=mres.rounds,
            iterations=mres.iterations,
            lp_seconds=mres.seconds,
            build_seconds=t_lp - t_build,
        )
        status, text, coefs, lp_value = mres.status, mres.message, mres.coefficients, mres.peak
        if status is Status.INFEASIBLE:
            best, _ = best_alone(problem)
            short = best.sum(axis=0) - problem.production
            bad = np.flatnonzero(mask & (short < min_margin))
            bad = bad[np.argsort(short[bad])]
            where = (
                f"; even alone, {_name_points(problem, bad)} cannot reach it (best "
                f"{float(short[bad[0]]):.6g} at {problem.point_label(int(bad[0]))})"
                if bad.size
                else " for all points at once"
            )
            text = (
                f"no controller within the speed limits keeps the stability margin >= "
                f"{min_margin:g} field units/s (--min-margin){where}; lower --min-margin or use "
                f"--objective margin to see the largest margin possible"
            )
            infeasible = bad
    if status is not Status.OPTIMAL:
        profiles = [_max_speed_profile(r) for r in problem.robots]
        return _result(
            problem,
            objective,
            status,
            profiles,
            None,
            text if status is Status.INFEASIBLE else f"HiGHS: {text}",
            infeasible,
            lp_value,
            min_margin,
            constant,
            stats,
            None,
        )

    profiles = [b.render(a) for b, a in zip(bases, coefs, strict=True)]
    stats["seconds"] = time.perf_counter() - t0
    return _verify_and_wrap(
        problem, objective, profiles, bases, coefs, lp_value, min_margin, constant, stats
    )


def _constant_comparison(problem: ControlProblem) -> ConstantSpeedComparison:
    profiles = [_max_speed_profile(r) for r in problem.robots]
    slack = point_slack(problem, profiles)
    mask = counted_points(problem)
    margin = float(np.min(slack[mask])) if mask.any() else float("inf")
    peak = None
    if len(problem.robots) == 1:
        r = problem.robots[0]
        peak = float(
            np.max(steady_state_peak(r.arcs, r.consumption, problem.production, profiles[0]))
        )
    return ConstantSpeedComparison(margin, peak, np.array([p.period for p in profiles]))


def _verify_and_wrap(
    problem: ControlProblem,
    objective: str,
    profiles: list[SpeedProfile],
    bases: list[Basis],
    coefs: tuple[FloatArray, ...],
    lp_value: float,
    min_margin: float,
    constant: ConstantSpeedComparison,
    stats: dict[str, Any],
) -> Solution:
    def refuse(msg: str, peak: float | None) -> Solution:
        """A "success" that did not survive recomputation: status ERROR, nothing binding."""
        return _result(
            problem, objective, Status.ERROR, profiles, peak, msg, np.zeros(0, dtype=np.intp),
            lp_value, min_margin, constant, stats, (bases, coefs),
        )

    slack = point_slack(problem, profiles)
    mask = counted_points(problem)
    margin = float(np.min(slack[mask]))
    peak = None
    for r, b, a, prof in zip(problem.robots, bases, coefs, profiles, strict=True):
        if b.is_cells:
            continue
        # The rendering must keep the smooth traversal time of every fine cell.
        quad = quadrature_cell_times(b, a)
        err = float(np.max(np.abs(prof.cell_times - quad) / quad))
        if err > REL_TOL * 1e-3:
            msg = (
                f"verification failed: robots[{r.index}] ({r.name}) rendering of the smooth "
                f"speed differs from quadrature by {err:.3g} (relative)"
            )
            return refuse(msg, None)
    if objective == "margin":
        tol = _verify_tolerance(problem, lp_value)
        if abs(margin - lp_value) > tol:
            msg = (
                f"verification failed: the margin recomputed from the returned speeds is "
                f"{margin:.9g} but the LP reported {lp_value:.9g} (tolerance {tol:.3g})"
            )
            return refuse(msg, None)
        if margin <= tol:
            bad = np.flatnonzero(mask & (slack <= tol))
            bad = bad[np.argsort(slack[bad])]
            binding_limits = _binding_limits(problem, bases, coefs)
            msg = (
                f"no controller within the speed limits stabilises every point at once: the "
                f"best margin is {margin:.6g} <= 0 field units/s; points that cannot be "
                f"stabilised together: {_name_points(problem, bad)}; limits binding at the "
                f"optimum: {binding_limits} — lower the minimum speeds, raise the "
                f"consumption or add coverage"
            )
            return _result(
                problem,
                objective,
                Status.INFEASIBLE,
                profiles,
                None,
                msg,
                bad,
                lp_value,
                min_margin,
                constant,
                stats,
                (bases, coefs),
            )
    else:
        r = problem.robots[0]
        per_point = steady_state_peak(r.arcs, r.consumption, problem.production, profiles[0])
        peak = float(np.max(per_point))
        tol = _verify_tolerance(problem, lp_value) + REL_TOL * abs(lp_value)
        mtol = _verify_tolerance(problem, min_margin)
        if not np.isfinite(peak) or abs(peak - lp_value) > tol or margin < min_margin - mtol:
            msg = (
                f"verification failed: the exact steady-state peak of the returned speeds is "
                f"{peak:.9g} (LP {lp_value:.9g}, tolerance {tol:.3g}) and the recomputed "
                f"margin is {margin:.9g} (required {min_margin:.9g})"
            )
            return refuse(msg, peak)
    binding = np.flatnonzero(mask & (slack <= margin + _verify_tolerance(problem, margin)))
    return _result(
        problem,
        objective,
        Status.OPTIMAL,
        profiles,
        peak,
        "verified",
        binding,
        lp_value,
        min_margin,
        constant,
        stats,
        (bases, coefs),
        slack=slack,
    )


def _binding_limits(
    problem: ControlProblem, bases: list[Basis], coefs: tuple[FloatArray, ...]
) -> str:
    parts = []
    for r, b, a in zip(problem.robots, bases, coefs, strict=True):
        at_min = np.isfinite(b.upper) & (a >= b.upper * (1 - 1e-9))
        if at_min.any():
            parts.append(
                f"robots[{r.index}].speed.min ({r.name}, {int(at_min.sum())} of "
                f"{b.size} cells at v_min = {float(np.max(r.v_min)):.6g} m/s)"
            )
    return "; ".join(parts) if parts else "none at v_min (the coverage itself conflicts)"


def _result(
    problem: ControlProblem,
    objective: str,
    status: Status,
    profiles: list[SpeedProfile],
    peak: float | None,
    message: str,
    points: NDArray[np.intp],
    lp_value: float,
    min_margin: float,
    constant: ConstantSpeedComparison,
    stats: dict[str, Any],
    basis_info: tuple[list[Basis], tuple[FloatArray, ...]] | None,
    slack: FloatArray | None = None,
) -> Solution:
    if slack is None:
        slack = point_slack(problem, profiles)
    mask = counted_points(problem)
    margin = float(np.min(slack[mask])) if mask.any() else float("inf")
    wait = np.asarray(problem.waiting)
    if np.any(wait > 0):
        nominal = point_slack(problem, profiles, np.zeros(wait.size))
        stats = {
            **stats,
            "waiting_per_lap": {
                r.name: float(w) for r, w in zip(problem.robots, wait, strict=True)
            },
            "nominal_margin": float(np.min(nominal[mask])) if mask.any() else float("inf"),
        }
    robots = []
    for k, (r, prof) in enumerate(zip(problem.robots, profiles, strict=True)):
        coef = knots = None
        info: dict[str, Any] = {
            "kind": r.basis,
            "count": r.count,
            "degree": r.degree,
            "merge_tolerance": r.merge_tolerance,
        }
        if basis_info is not None:
            b, a = basis_info[0][k], basis_info[1][k]
            info["count"] = b.size
            if not b.is_cells:
                coef, knots = a, b.knots
            else:
                info["degree"] = 0
        robots.append(RobotSolution(r.name, r.length, prof, prof.period, info, coef, knots))
    infeasible = tuple(int(i) for i in points) if status is Status.INFEASIBLE else ()
    binding = points if status is Status.OPTIMAL else np.zeros(0, dtype=np.intp)
    return Solution(
        objective,
        status,
        margin,
        peak,
        tuple(robots),
        slack,
        binding,
        constant,
        message,
        infeasible,
        lp_value,
        min_margin,
        stats,
    )
