"""``solve``: validate in, solve behind the HiGHS seam, verify out."""

from __future__ import annotations

import dataclasses
import importlib
import time
from collections.abc import Iterator, Mapping
from typing import Any, ClassVar, cast

import numpy as np
from numpy.typing import NDArray

from persimon.controllers import (
    _stage_fastest,
    _stage_none,
    _stage_smooth,
)
from persimon.controllers._basis import Basis, build_basis, quadrature_cell_times
from persimon.controllers._diagnose import diagnose_alone, name_points
from persimon.controllers._highs import Status
from persimon.controllers._objective import Objective, Optimum, Options
from persimon.controllers._prefix import uses_prefix
from persimon.controllers._problem import ControlProblem, RobotProblem, accel_limited
from persimon.controllers._schedule import resolve_schedule, solve_scheduled
from persimon.controllers._solution import ConstantSpeedComparison, RobotSolution, Solution
from persimon.controllers._stages import Then
from persimon.controllers._tolerance import REL_TOL
from persimon.controllers._verify import (
    counted_points,
    point_slack,
    steady_state_peak,
    waiting_array,
)
from persimon.errors import InputError
from persimon.motion import SpeedProfile

__all__ = ["OBJECTIVES", "THEN", "solve"]

FloatArray = NDArray[np.float64]

class _Objectives(Mapping[str, Objective]):
    """Objective modules by name, each imported when it is first looked up (a margin solve
    does not load the minmax LPs)."""

    _MODULES: ClassVar[dict[str, str]] = {"margin": "persimon.controllers._objective_margin",
                                          "minmax": "persimon.controllers._objective_minmax"}

    def __getitem__(self, name: str) -> Objective:
        return cast(Objective, importlib.import_module(self._MODULES[name]))

    def __iter__(self) -> Iterator[str]:
        return iter(self._MODULES)

    def __len__(self) -> int:
        return len(self._MODULES)


#: The objectives, by the name ``solve(objective=...)`` and ``--objective`` take.
OBJECTIVES: Mapping[str, Objective] = _Objectives()

#: The stages after the first, by the name ``solve(then=...)`` and ``--then`` take.
THEN: dict[str, Then] = {
    "smooth": _stage_smooth,
    "fastest": _stage_fastest,
    "none": _stage_none,
}

#: Default ``--optimality-gap``: relative room left to each kept objective.
OPTIMALITY_GAP = 1e-6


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


def _max_speed_profile(r: RobotProblem) -> SpeedProfile:
    return SpeedProfile(r.limit_breakpoints, r.v_max)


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
    then: str = "smooth",
    optimality_gap: float = OPTIMALITY_GAP,
    schedule: str | None = None,
    **schedule_options: Any,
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
    schedule : {"independent", "synchronised"}, optional
        ``synchronised`` (default for minmax with >= 2 robots): one common period, planned
        phases, conflict-free zones (theory §12; ``schedule_options``: ``zones``, ``min_gap``,
        ``laps``, ``seeds``). One robot always uses the §4 LP.

    then : {"smooth", "fastest", "none"}
        What to optimise once the objective is kept within ``optimality_gap`` of its optimum
        (for minmax: after the margin is first maximised at the optimal peak), followed by a
        strictly convex tie-break that makes the profile unique. ``smooth``: least total
        variation of the slowness along each path; ``fastest``: most laps per hour
        (``Σ 1/T_r``); ``none``: the first LP's vertex as HiGHS returns it.
    optimality_gap : float
        Relative room (>= 0) left to each kept objective; at least what HiGHS's primal
        tolerance can move it by.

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
    if then not in THEN:
        msg = f"--then must be one of {', '.join(THEN)} (got {then!r})"
        raise InputError(msg)
    if not (np.isfinite(optimality_gap) and 0 <= optimality_gap < 1):
        msg = f"--optimality-gap must be a relative gap in [0, 1) (got {optimality_gap})"
        raise InputError(msg)
    options = Options(
        min_margin=min_margin,
        row_generation=row_generation,
        then=None if then == "none" else THEN[then],
        then_name=then,
        optimality_gap=optimality_gap,
    )
    strategy = OBJECTIVES[objective]
    source = None if isinstance(problem, ControlProblem) else problem
    if not isinstance(problem, ControlProblem):
        problem = ControlProblem.from_scenario(problem, basis=basis, count=count, degree=degree)
    else:
        problem = _with_basis(problem, basis, count, degree)
    if waiting_per_lap is not None:
        problem = dataclasses.replace(problem, waiting=waiting_array(problem, waiting_per_lap))
    sched = resolve_schedule(objective, len(problem.robots), schedule)
    if sched != "independent":
        # Schedules other than independent own their LPs, certificate and Solution (§12).
        if waiting_per_lap is not None:
            msg = "waiting_per_lap applies to --schedule independent only (synchronised plans "
            msg += "never wait)"
            raise InputError(msg)
        if objective == "margin":
            strategy.check(problem, options)  # v_min > 0, no --min-margin: as independent
        return solve_scheduled(source, problem, objective, sched, min_margin=min_margin,
                               constant=_constant_comparison(problem), **schedule_options)
    if schedule_options:
        msg = f"{', '.join(sorted(schedule_options))}: only for --schedule synchronised"
        raise InputError(msg)
    strategy.check(problem, options)

    constant = _constant_comparison(problem)
    diag = diagnose_alone(problem)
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
    # Aligned cells under the margin objective use prefix-time rows (_prefix): Φ, one entry per
    # cell under every arc, is not needed there and would dominate time and memory at scale.
    skip_phi = objective in ("margin", "minmax") and uses_prefix(bases, problem.n_points)
    phis = [] if skip_phi else [b.phi(r.arcs) for b, r in zip(bases, problem.robots, strict=True)]
    mask = counted_points(problem)
    t_lp = time.perf_counter()
    optimum = strategy.optimise(problem, bases, phis, mask, options)
    stats: dict[str, Any] = {
        "basis_sizes": [b.size for b in bases],
        **optimum.stats,
        "build_seconds": t_lp - t_build,
    }
    if optimum.status is not Status.OPTIMAL:
        profiles = [_max_speed_profile(r) for r in problem.robots]
        st = optimum.status
        return _result(
            problem,
            objective,
            st,
            profiles,
            None,
            optimum.message if st is Status.INFEASIBLE else f"HiGHS: {optimum.message}",
            optimum.infeasible,
            optimum.value,
            min_margin,
            constant,
            stats,
            None,
        )

    profiles = [b.render(a) for b, a in zip(bases, optimum.coefficients, strict=True)]
    if accel_limited(problem):
        # Acceleration limits: the LP optimum is the start of the sequential LP on the
        # drivable motion (controllers/_accel.py); its exact figure is what gets verified.
        from persimon.controllers._accel import refine

        acc = refine(problem, bases, optimum.coefficients, mask, objective,
                     min_margin=min_margin, then=options.then_name)
        # The cell optimum the ramps started from: ramps can also ADD margin (a ramp is a
        # speed no cell has; docs/controllers.md), which says the basis is coarse.
        cell_optimum = float(optimum.value)
        optimum = dataclasses.replace(optimum, coefficients=acc.coefficients, value=acc.value)
        profiles = list(acc.motions)  # type: ignore[arg-type]  # duck-typed (time_to, period)
        stats["acceleration"] = {
            **acc.stats,
            "cell_optimum": cell_optimum,
            "above_cell_optimum": objective == "margin"
            and acc.value > cell_optimum + optimality_gap * abs(cell_optimum),
        }
        if not acc.feasible:
            slack = point_slack(problem, profiles)
            bad = np.flatnonzero(mask & (slack < min_margin))
            bad = bad[np.argsort(slack[bad])]
            lowest = float(np.min(slack[mask]))
            msg = (
                f"no drivable plan within the acceleration limits keeps the stability margin "
                f">= {min_margin:g} field units/s: the best found is {lowest:.6g} at "
                f"{name_points(problem, bad)}; raise speed.max_accel / max_decel, or use "
                "--objective margin to see the best margin"
            )
            return _result(
                problem, objective, Status.INFEASIBLE, profiles, None, msg, bad, optimum.value,
                min_margin, constant, stats, (bases, optimum.coefficients),
            )
    stats["seconds"] = time.perf_counter() - t0
    return _verify_and_wrap(problem, objective, profiles, bases, optimum, options, constant, stats)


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
    optimum: Optimum,
    options: Options,
    constant: ConstantSpeedComparison,
    stats: dict[str, Any],
) -> Solution:
    coefs = optimum.coefficients
    slack = point_slack(problem, profiles)
    for r, b, a, prof in zip(problem.robots, bases, coefs, profiles, strict=True):
        if b.is_cells:
            continue
        # The rendering must keep the smooth traversal time of every fine cell.
        quad = quadrature_cell_times(b, a)
        cells = getattr(prof, "profile", prof)  # a drivable motion: check its cell profile
        err = float(np.max(np.abs(cells.cell_times - quad) / quad))
        if err > REL_TOL * 1e-3:
            msg = (
                f"verification failed: robots[{r.index}] ({r.name}) rendering of the smooth "
                f"speed differs from quadrature by {err:.3g} (relative)"
            )
            return _result(
                problem,
                objective,
                Status.ERROR,
                profiles,
                None,
                msg,
                np.zeros(0, dtype=np.intp),
                optimum.value,
                options.min_margin,
                constant,
                stats,
                (bases, coefs),
            )
    verdict = OBJECTIVES[objective].verify(problem, profiles, bases, slack, optimum, options)
    return _result(
        problem,
        objective,
        verdict.status,
        profiles,
        verdict.peak,
        verdict.message,
        verdict.points,
        optimum.value,
        options.min_margin,
        constant,
        stats,
        (bases, coefs),
        slack=slack if verdict.status is Status.OPTIMAL else None,
    )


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
