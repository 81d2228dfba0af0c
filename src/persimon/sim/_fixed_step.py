"""Fixed-step (explicit Euler) simulator: an independent cross-check and a baseline.

It shares nothing with the event integrator but the inputs: membership is looked up
from each robot's position at every step, and the field is advanced by
``Z <- max(0, Z + dt (p - Σ_r c_r 1[covered_r]))``. Its error is O(dt) and it misses any
coverage shorter than one step; it is never the default.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.errors import InputError
from persimon.motion import Trajectory
from persimon.sim._events import ArcsLike, arc_points
from persimon.sim._result import SimulationResult
from persimon.sim._simulate import field_inputs

__all__ = ["simulate_fixed_step"]

FloatArray = NDArray[np.float64]

#: Steps whose positions are interpolated at once (bounds memory).
_BATCH = 4096


def simulate_fixed_step(
    arcs: Sequence[ArcsLike],
    consumption: ArrayLike,
    production: ArrayLike,
    trajectories: Sequence[Trajectory],
    duration: float,
    dt: float,
    *,
    t_start: float | None = None,
    initial_field: ArrayLike = 0.0,
    true_production: ArrayLike | None = None,
    samples: int = 500,
    names: Sequence[str] | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Explicit Euler integration of the clamped field with step ``dt`` seconds.

    Same inputs as :func:`persimon.sim.simulate_arrays` (deterministic production only).
    The step is shortened to divide ``duration`` exactly. ``max_field`` is taken at the
    step nearest each sample time.

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> from persimon.motion import SpeedProfile, Trajectory
    >>> arcs = NS(length=10.0, n_points=1, indptr=np.array([0, 1]),
    ...           start=np.array([2.0]), end=np.array([3.0]))
    >>> tr = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), 0.0, 30.0)
    >>> r = simulate_fixed_step([arcs], [[20.0]], [1.0], [tr], 30.0, dt=0.01)
    >>> round(r.peak_field, 1)          # exact: p (T - τ) = 9
    9.0
    """
    R = len(arcs)
    if R == 0 or len(trajectories) != R:
        msg = f"need one trajectory per robot: {R} arc sets, {len(trajectories)} trajectories"
        raise InputError(msg)
    N = int(arcs[0].n_points)
    c = np.asarray(consumption, dtype=np.float64)
    if c.ndim == 1 and c.shape == (R,):
        c = np.repeat(c[:, None], N, axis=1)
    if c.shape != (R, N):
        msg = f"consumption must have shape ({R}, {N}) (got {c.shape})"
        raise InputError(msg)
    z, p = field_inputs(N, production, initial_field, true_production)
    duration = float(duration)
    dt = float(dt)
    if not (duration > 0 and np.isfinite(duration)) or not (dt > 0 and np.isfinite(dt)):
        msg = f"duration and dt must be > 0 s (got {duration}, {dt})"
        raise InputError(msg)
    t0 = trajectories[0].t0 if t_start is None else float(t_start)
    n_steps = max(1, int(np.ceil(duration / dt - 1e-9)))
    h = duration / n_steps
    a = [np.asarray(x.start, dtype=np.float64) for x in arcs]
    b = [np.asarray(x.end, dtype=np.float64) for x in arcs]
    L = [float(x.length) for x in arcs]
    owner = [arc_points(x) for x in arcs]
    w = [c[r, owner[r]] for r in range(R)]
    times = np.linspace(t0, t0 + duration, int(samples))
    sample_step = np.rint((times - t0) / h).astype(np.int64)
    max_field = np.zeros(times.size)
    peak = z.copy()
    next_sample = 0
    while next_sample < times.size and sample_step[next_sample] == 0:
        max_field[next_sample] = z.max(initial=0.0)
        next_sample += 1
    for n0 in range(0, n_steps, _BATCH):
        n1 = min(n_steps, n0 + _BATCH)
        tb = t0 + h * np.arange(n0, n1)
        pos = [np.mod(trajectories[r].position(tb), L[r]) for r in range(R)]
        for k in range(n1 - n0):
            rate = p.copy()
            for r in range(R):
                sw = pos[r][k]
                # Closed arc [a, b]; a wrap-around arc (b > L) also holds sw + L.
                inside = ((a[r] <= sw) & (sw <= b[r])) | ((a[r] <= sw + L[r]) & (sw + L[r] <= b[r]))
                if inside.any():
                    rate -= np.bincount(owner[r][inside], weights=w[r][inside], minlength=N)
            z = np.maximum(0.0, z + h * rate)
            np.maximum(peak, z, out=peak)
            step = n0 + k + 1
            while next_sample < times.size and sample_step[next_sample] == step:
                max_field[next_sample] = z.max(initial=0.0)
                next_sample += 1
        if progress is not None:
            progress(n1 / n_steps)
    names = tuple(names) if names is not None else tuple(f"robot{r}" for r in range(R))
    return SimulationResult(
        duration=duration,
        peak_field=float(peak.max(initial=0.0)),
        final_field=z,
        peak_per_point=peak,
        times=times,
        max_field=max_field,
        robot_names=names,
        trajectories=tuple(trajectories),
        t_start=t0,
        method="fixed-step",
        dt=h,
        metadata={"production": "deterministic"},
    )
