"""Public simulation entry points: scenario level and array level."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.errors import InputError
from persimon.motion import DrivableProfile, SpeedProfile, Trajectory
from persimon.sim._events import ArcsLike, DepositSource, integrate
from persimon.sim._result import SimulationResult

__all__ = ["as_trajectories", "field_inputs", "run_window", "simulate", "simulate_arrays"]

FloatArray = NDArray[np.float64]


def _per_point(value: ArrayLike, n_points: int, what: str) -> FloatArray:
    """``value`` as one finite number >= 0 per point, shape (N,); a scalar is broadcast."""
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n_points, float(a))
    if a.shape != (n_points,):
        msg = (
            f"{what} must be one number or one value per point, shape ({n_points},) "
            f"(got {a.shape})"
        )
        raise InputError(msg)
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        i = int(np.flatnonzero(~(np.isfinite(a) & (a >= 0)))[0])
        msg = f"{what} at points[{i}] must be finite and >= 0 (got {a[i]})"
        raise InputError(msg)
    return a


def field_inputs(
    n_points: int,
    production: ArrayLike,
    initial_field: ArrayLike,
    true_production: ArrayLike | None,
) -> tuple[FloatArray, FloatArray]:
    """Validate and broadcast (initial field, production used by the field), each (N,)."""
    p = np.asarray(production, dtype=np.float64)
    if p.shape != (n_points,):
        msg = f"production must have one rate per point, shape ({n_points},) (got {p.shape})"
        raise InputError(msg)
    p = _per_point(p if true_production is None else true_production, n_points,
                   "production" if true_production is None else "true production")
    return _per_point(initial_field, n_points, "initial field"), p


def run_window(
    trajectories: Sequence[Trajectory], duration: float, t_start: float | None
) -> tuple[float, float]:
    """``(t0, t1)`` of a run of ``duration`` s, checked to lie inside every trajectory."""
    t0 = trajectories[0].t0 if t_start is None else float(t_start)
    t1 = t0 + duration
    for r, tr in enumerate(trajectories):
        if tr.t0 > t0 + 1e-12 * max(1.0, abs(t0)) or tr.t_end < t1 - 1e-9 * max(1.0, abs(t1)):
            msg = (
                f"robots[{r}] trajectory spans [{tr.t0}, {tr.t_end}] s but the run needs "
                f"[{t0}, {t1}] s; extend the trajectory or shorten the duration"
            )
            raise InputError(msg)
    return t0, t1


def simulate_arrays(
    arcs: Sequence[ArcsLike],
    consumption: ArrayLike,
    production: ArrayLike,
    trajectories: Sequence[Trajectory],
    duration: float,
    *,
    t_start: float | None = None,
    initial_field: ArrayLike = 0.0,
    true_production: ArrayLike | None = None,
    random_production: float | None = None,
    seed: int | None = None,
    samples: int = 500,
    snapshot_times: ArrayLike | None = None,
    names: Sequence[str] | None = None,
    progress: Callable[[float], None] | None = None,
    chunk_duration: float | None = None,
) -> SimulationResult:
    """Exact event-driven simulation on arrays, without a Scenario.

    Parameters
    ----------
    arcs : sequence of CoverageArcs, length R
        Coverage arcs of each robot (any object with ``length, n_points, indptr, start,
        end``), all over the same N points.
    consumption : array_like, shape (R, N) or (R,)
        Consumption rate ``c_r(q)`` (field units per second) while covered.
    production : array_like, shape (N,)
        Design production ``p(q)`` (field units per second).
    trajectories : sequence of Trajectory, length R
        Each must span ``[t_start, t_start + duration]``.
    duration : float
        Simulated time in seconds (> 0).
    t_start : float, optional
        Start time; default the first knot of ``trajectories[0]``.
    initial_field : float or array_like (N,)
        Field at ``t_start`` (>= 0).
    true_production : array_like (N,), optional
        The production the field really sees (model error); default ``production``.
    random_production : float, optional
        Rate scale ``k`` of compound Poisson production: deposits at rate ``k · p(q)`` per
        second with exponential sizes of mean ``1/k``, so the mean rate is ``p(q)`` (the
        true production). Exact between deposits.
    seed : int, optional
        Seed of the deposits (same seed, same run).
    samples : int
        Number of equally spaced sample times for ``max_field`` (>= 2), t_start and t_end
        included.
    snapshot_times : array_like, optional
        Times at which to keep the whole field (``result.snapshots``).
    names : sequence of str, optional
        Robot names (default ``robot0``, ...).
    progress : callable, optional
        Called with the completed fraction after each time chunk.
    chunk_duration : float, optional
        Length of one time chunk in seconds (default: about 24 events per point).

    Returns
    -------
    SimulationResult
    """
    R = len(arcs)
    if R == 0 or len(trajectories) != R:
        msg = f"need one trajectory per robot: {R} arc sets, {len(trajectories)} trajectories"
        raise InputError(msg)
    N = int(arcs[0].n_points)
    for r, a in enumerate(arcs):
        if int(a.n_points) != N:
            msg = f"arcs[{r}] covers {a.n_points} points; arcs[0] covers {N}"
            raise InputError(msg)
        if abs(float(a.length) - trajectories[r].length) > 1e-9 * max(1.0, float(a.length)):
            msg = (
                f"robots[{r}] trajectory is on a path of length {trajectories[r].length} m "
                f"but its coverage arcs are on a path of length {a.length} m"
            )
            raise InputError(msg)
    c = np.asarray(consumption, dtype=np.float64)
    if c.ndim == 1 and c.shape == (R,):
        c = np.repeat(c[:, None], N, axis=1)
    if c.shape != (R, N) or not np.all(np.isfinite(c)) or np.any(c < 0):
        msg = f"consumption must be finite rates >= 0 of shape ({R}, {N}) (got {c.shape})"
        raise InputError(msg)
    z0, p_true = field_inputs(N, production, initial_field, true_production)
    duration = float(duration)
    if not (np.isfinite(duration) and duration > 0):
        msg = f"duration must be a time > 0 s (got {duration})"
        raise InputError(msg)
    t0, t1 = run_window(trajectories, duration, t_start)
    samples = int(samples)
    if samples < 2:
        msg = f"samples must be >= 2 (got {samples})"
        raise InputError(msg)
    times = np.linspace(t0, t1, samples)
    snap_idx = None
    snap_t = None
    if snapshot_times is not None:
        snap_t = np.sort(np.asarray(snapshot_times, dtype=np.float64).ravel())
        tol = 1e-9 * max(1.0, abs(t0), abs(t1))
        if snap_t.size and (snap_t[0] < t0 - tol or snap_t[-1] > t1 + tol):
            msg = f"snapshot times must lie in [{t0}, {t1}] s"
            raise InputError(msg)
        snap_t = np.clip(snap_t, t0, t1)
        times = np.union1d(times, snap_t)
        snap_idx = np.searchsorted(times, snap_t)
    deposits = None
    meta: dict[str, Any] = {"production": "deterministic"}
    p_det = p_true
    if random_production is not None:
        k = float(random_production)
        if not (np.isfinite(k) and k > 0):
            msg = f"random production rate scale must be > 0 (got {random_production})"
            raise InputError(msg)
        deposits = DepositSource(p_true, k, seed)
        p_det = np.zeros(N)
        meta = {"production": "compound-poisson", "rate_scale": k, "seed": deposits.seed}
    # Clip trajectories to the run so the output carries only what was simulated.
    trs = tuple(_clip(tr, t0, t1) for tr in trajectories)
    out = integrate(
        arcs, c, p_det, trs, t0, t1, z0, times, deposits=deposits, snapshot_index=snap_idx,
        chunk_duration=chunk_duration, progress=progress,
    )
    names = tuple(names) if names is not None else tuple(f"robot{r}" for r in range(R))
    return SimulationResult(
        duration=duration,
        peak_field=float(out.peak.max(initial=0.0)),
        final_field=out.final,
        peak_per_point=out.peak,
        times=times,
        max_field=out.sample_max,
        robot_names=names,
        trajectories=trs,
        t_start=t0,
        peak_time=out.peak_time,
        n_coverage_events=out.n_coverage_events,
        n_deposits=out.n_deposits,
        snapshot_times=snap_t,
        snapshots=out.snapshots,
        metadata=meta,
    )


def _clip(tr: Trajectory, t0: float, t1: float) -> Trajectory:
    if tr.t_end < t1 or tr.t0 > t0:
        # Within the rounding tolerance checked by the caller: stretch the end knots so the
        # trajectory spans the run exactly (the knot relations still hold to rounding).
        t = tr.t.copy()
        t[-1] = max(t[-1], t1)
        t[0] = min(t[0], t0)
        tr = Trajectory(t, tr.s, tr.length, tr.v, tr.a)
    if tr.t0 < t0:
        tr = tr.split_at(t0)[1]
    if tr.t_end > t1:
        tr = tr.split_at(t1)[0]
    return tr


def as_trajectories(
    scenario: Any, motion: Any, duration: float, *, from_rest: bool = False
) -> tuple[tuple[str, ...], tuple[Trajectory, ...]]:
    """Names and trajectories of the scenario's robots from profiles or trajectories.

    ``motion`` is a Solution (each robot drives ``.robots[r].motion``, its drivable
    profile), a mapping name -> SpeedProfile, DrivableProfile or Trajectory, or a sequence of
    them in scenario order. Profiles start at each robot's ``start`` at t = 0 and last
    ``duration`` seconds, already in their periodic motion (``from_rest=True``: at rest,
    ramping up at ``max_accel``).
    """
    robots = scenario.robots
    names = tuple(str(r.name) for r in robots)
    items: list[Any]
    if hasattr(motion, "robots") and not isinstance(motion, Mapping):
        by_name = {str(rs.name): rs.motion for rs in motion.robots}
        motion = by_name
    if isinstance(motion, Mapping):
        missing = [n for n in names if n not in motion]
        if missing:
            msg = (
                f"no speed profile or trajectory for robot {missing[0]!r}; expected one for "
                f"each of {list(names)} (got {sorted(map(str, motion))})"
            )
            raise InputError(msg)
        items = [motion[n] for n in names]
    else:
        items = list(motion)
        if len(items) != len(names):
            msg = f"need one profile or trajectory per robot ({len(names)}), got {len(items)}"
            raise InputError(msg)
    trs = []
    for r, (robot, item) in enumerate(zip(robots, items, strict=True)):
        L = float(robot.path.length)
        if isinstance(item, SpeedProfile | DrivableProfile):
            if abs(item.length - L) > 1e-6 * max(1.0, L):
                msg = (
                    f"robots[{r}] ({robot.name!r}) speed profile ends at {item.length} m but "
                    f"the path is {L} m long; solve again for this scenario"
                )
                raise InputError(msg)
            cells = item.profile if isinstance(item, DrivableProfile) else item
            prof = SpeedProfile(np.append(cells.breakpoints[:-1], L), cells.speed)
            drv = (
                DrivableProfile(prof, item.max_accel, item.max_decel)
                if isinstance(item, DrivableProfile)
                else DrivableProfile(prof)
            )
            trs.append(
                Trajectory.from_profile(drv, float(robot.start), duration, from_rest=from_rest)
            )
        elif isinstance(item, Trajectory):
            trs.append(item)
        else:
            msg = (
                f"robots[{r}] motion must be a SpeedProfile, DrivableProfile or Trajectory "
                f"(got {type(item)})"
            )
            raise InputError(msg)
    return names, tuple(trs)


def simulate(
    scenario: Any,
    motion: Any,
    duration: float,
    *,
    initial_field: ArrayLike = 0.0,
    true_production: ArrayLike | None = None,
    random_production: float | None = None,
    seed: int | None = None,
    samples: int = 500,
    snapshot_times: ArrayLike | None = None,
    progress: Callable[[float], None] | None = None,
    from_rest: bool = False,
) -> SimulationResult:
    """Simulate the field of a scenario exactly, from event to event.

    Parameters
    ----------
    scenario : Scenario
        Gives points, production, consumption and coverage arcs.
    motion : Solution, mapping or sequence
        Speed profiles (robots start at ``robot.start`` at t = 0) or trajectories (e.g.
        with stops from the collision supervisor), by robot name or in scenario order.
    duration : float
        Seconds to simulate from t = 0 (trajectories: from their first knot).
    initial_field, true_production, random_production, seed, samples, snapshot_times, progress
        As in :func:`simulate_arrays`.
    from_rest : bool
        Robots driving profiles start at rest and ramp up within their acceleration limits
        (default: already in their periodic motion at t = 0).

    Returns
    -------
    SimulationResult
    """
    names, trs = as_trajectories(scenario, motion, float(duration), from_rest=from_rest)
    arcs = scenario.coverage()
    fm = getattr(scenario, "field_model", None)
    if fm is not None and fm.is_kalman:
        # The variance field (theory §9): no production, no deposits; the initial field is
        # the initial variance.
        if true_production is not None or random_production is not None:
            msg = (
                "--true-production and --random-production apply to the linear field; this "
                "scenario has field.model: kalman (set field.process_noise instead)"
            )
            raise InputError(msg)
        from persimon.sim._kalman import simulate_kalman_arrays

        return simulate_kalman_arrays(
            arcs, trs, duration, process_noise=fm.process_noise,
            measurement_noise=fm.measurement_noise, initial_variance=initial_field,
            samples=samples, snapshot_times=snapshot_times, names=names,
        )
    c = np.stack([np.asarray(r.consumption, dtype=np.float64) for r in scenario.robots])
    return simulate_arrays(
        arcs, c, scenario.points.production, trs, duration, initial_field=initial_field,
        true_production=true_production, random_production=random_production, seed=seed,
        samples=samples, snapshot_times=snapshot_times, names=names, progress=progress,
    )
