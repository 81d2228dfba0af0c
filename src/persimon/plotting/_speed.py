"""The speed controller of one robot: the path coloured by speed, and ``v(s)`` with its limits."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import unique
from persimon.errors import InputError
from persimon.motion import DrivableProfile
from persimon.plotting._common import (
    SPEED_CMAP,
    axes_colorbar,
    legend_below,
    robot_color,
    set_equal_limits,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.collections import LineCollection
    from matplotlib.colorbar import Colorbar
    from matplotlib.lines import Line2D

__all__ = ["SpeedArtists", "drivable_xy", "plot_speed_profile", "speed_segments", "step_xy"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SpeedArtists:
    """What :func:`plot_speed_profile` drew.

    Attributes
    ----------
    path_ax : Axes or None
        The map panel (``None`` when only the ``v(s)`` panel was requested).
    speed_ax : Axes
        The ``v(s)`` panel.
    path : LineCollection or None
        The path cut into segments, each coloured by its speed; ``path.get_array()`` holds
        the speed (m/s) of each segment.
    speed : Line2D
        ``v(s)`` as a step line: x is arc length (m), y speed (m/s).
    v_min, v_max : Line2D
        The speed limits as step lines over the same axis.
    colorbar : Colorbar or None
    """

    path_ax: Axes | None
    speed_ax: Axes
    path: LineCollection | None
    speed: Line2D
    v_min: Line2D
    v_max: Line2D
    colorbar: Colorbar | None


def step_xy(breakpoints: ArrayLike, values: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Vertices of the step line of a piecewise-constant function.

    Parameters
    ----------
    breakpoints : array_like, shape (J + 1,)
    values : array_like, shape (J,)
        Value on ``[breakpoints[j], breakpoints[j + 1])``.

    Returns
    -------
    x, y : ndarray, shape (2 J,)
        Each cell contributes its two end points at its own value, so the line is exact
        (vertical jumps at the breakpoints, nothing interpolated).

    Examples
    --------
    >>> x, y = step_xy([0.0, 1.0, 3.0], [2.0, 0.5])
    >>> x.tolist(), y.tolist()
    ([0.0, 1.0, 1.0, 3.0], [2.0, 2.0, 0.5, 0.5])
    """
    b = np.asarray(breakpoints, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    x = np.column_stack([b[:-1], b[1:]]).ravel()
    y = np.repeat(v, 2)
    return x, y


def drivable_xy(motion: DrivableProfile, per_ramp: int = 24) -> tuple[FloatArray, FloatArray]:
    """Points of ``v_d(s)`` for a line plot: two per cruise piece, ``per_ramp`` per ramp.

    ``v_d = sqrt(v0² + 2 a x)`` is curved on a ramp, so it is sampled there; a cruise piece
    is drawn by its ends, and a jump (no limit) is the vertical step between one piece's last
    point and the next one's first (without limits: exactly the cell steps).
    """
    xs: list[FloatArray] = []
    ys: list[FloatArray] = []
    k = motion.knots
    for i in range(motion.e0.size):
        u = np.linspace(0.0, 1.0, 2 if motion.accel[i] == 0.0 else per_ramp)
        xs.append(k[i] + (k[i + 1] - k[i]) * u)
        e = motion.e0[i] + (motion.e1[i] - motion.e0[i]) * u
        ys.append(np.sqrt(np.maximum(e, 0.0)))
    return np.concatenate(xs), np.concatenate(ys)


def speed_segments(
    path: Any, profile: Any, *, max_step: float | None = None
) -> tuple[FloatArray, FloatArray]:
    """Cut ``path`` into straight segments that each lie in one cell of ``profile``.

    Parameters
    ----------
    path : ClosedPath
        Uses ``vertices``, ``cumulative`` (or ``length``) and ``point_at(s)``.
    profile : SpeedProfile
        Uses ``breakpoints`` and ``speed_at(s)``.
    max_step : float, optional
        Longest segment in metres (default ``L / 400``), so curved stretches look smooth.

    Returns
    -------
    segments : ndarray, shape (K, 2, 2)
        Start and end point of each segment, metres.
    speed : ndarray, shape (K,)
        The profile's speed on each segment (m/s), read at its mid arc length; exact because
        every breakpoint of the profile is a segment end.
    """
    L = float(path.length)
    cum = np.asarray(getattr(path, "cumulative", [0.0, L]), dtype=np.float64)
    step = L / 400 if max_step is None else float(max_step)
    knots = unique(
        np.concatenate(
            [
                cum,
                np.asarray(
                    profile.knots if hasattr(profile, "knots") else profile.breakpoints,
                    dtype=np.float64,
                ),
                np.arange(0.0, L, step),
                [L],
            ]
        )
    )
    knots = knots[(knots >= 0) & (knots <= L)]
    xy = np.asarray(path.point_at(knots), dtype=np.float64)
    xy[-1] = xy[0] if np.isclose(knots[-1], L) else xy[-1]
    segments = np.stack([xy[:-1], xy[1:]], axis=1)
    mids = 0.5 * (knots[:-1] + knots[1:])
    return segments, np.asarray(profile.speed_at(mids), dtype=np.float64)


def _robot_index(scenario: Any, robot: int | str) -> int:
    names = [r.name for r in scenario.robots]
    if isinstance(robot, str):
        if robot not in names:
            msg = f"robot {robot!r} is not in the scenario (robots: {', '.join(names)})"
            raise InputError(msg)
        return names.index(robot)
    if not 0 <= int(robot) < len(names):
        msg = f"robot index must be in 0..{len(names) - 1} (got {robot})"
        raise InputError(msg)
    return int(robot)


def plot_speed_profile(
    scenario: Any,
    solution: Any,
    robot: int | str = 0,
    ax: Axes | Sequence[Axes] | None = None,
    *,
    colorbar: bool = True,
) -> SpeedArtists:
    """Draw robot ``robot``'s speed controller: on its path, and as ``v(s)`` with its limits.

    Parameters
    ----------
    scenario : Scenario
        Uses ``robots[r].path`` (``ClosedPath``) and ``robots[r].speed`` (``SpeedLimits`` with
        ``breakpoints``, ``v_min``, ``v_max`` in m/s).
    solution : Solution or SpeedProfile
        Uses ``robots[r].profile`` (a ``SpeedProfile``); a bare ``SpeedProfile`` is accepted.
    robot : int or str
        Index or name of the robot.
    ax : Axes or pair of Axes, optional
        ``(map_axes, speed_axes)`` to draw both panels, a single Axes for the ``v(s)`` panel
        only, or ``None`` for a new headless figure with both panels.
    colorbar : bool
        Add a speed colour bar to the map panel.

    Returns
    -------
    SpeedArtists
    """
    from matplotlib.collections import LineCollection

    r = _robot_index(scenario, robot)
    rob = scenario.robots[r]
    # The motion the robot drives: its cell speeds with the acceleration ramps (if limited).
    profile = solution if hasattr(solution, "speed_at") else solution.robots[r].motion
    if not isinstance(profile, DrivableProfile):
        profile = DrivableProfile(profile)
    if abs(float(profile.length) - float(rob.path.length)) > 1e-6 * max(1.0, rob.path.length):
        msg = (
            f"the speed profile of robot {rob.name!r} is {profile.length:g} m long but its path "
            f"is {rob.path.length:g} m; pass the solution of the same scenario"
        )
        raise InputError(msg)

    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11.0, 4.4), layout="constrained")
        path_ax, speed_ax = fig.subplots(1, 2, width_ratios=[1.0, 1.4])
    elif isinstance(ax, Sequence):
        path_ax, speed_ax = ax
    else:
        path_ax, speed_ax = None, ax

    lc = None
    cbar = None
    limits = rob.speed
    vmin_all = float(np.min(limits.v_min))
    vmax_all = float(np.max(limits.v_max))
    if path_ax is not None:
        segments, seg_speed = speed_segments(rob.path, profile)
        lc = LineCollection(list(segments), cmap=SPEED_CMAP, linewidths=4, capstyle="round")
        lc.set_array(seg_speed)
        lc.set_clim(min(vmin_all, float(seg_speed.min())), max(vmax_all, float(seg_speed.max())))
        path_ax.add_collection(lc)
        start = float(getattr(rob, "start", 0.0))
        p0 = np.asarray(rob.path.point_at(start), dtype=np.float64)
        path_ax.plot(
            *p0,
            marker="o",
            color="black",
            ms=6,
            zorder=5,
            ls="none",
            label="start (s = 0)" if start == 0 else f"start (s = {start:g} m)",
        )
        # Direction of travel, so v(s) on the right panel can be read off along the path.
        tangent = np.asarray(rob.path.point_at(start + 0.02 * rob.path.length)) - p0
        path_ax.annotate(
            "",
            xy=tuple(p0 + tangent),
            xytext=tuple(p0),
            arrowprops={"arrowstyle": "->", "color": "black", "lw": 1.5},
        )
        set_equal_limits(
            path_ax,
            segments.reshape(-1, 2),
            pad=0.05 * float(np.ptp(segments.reshape(-1, 2))) + 1e-9,
        )
        path_ax.set_xlabel("x (m)")
        path_ax.set_ylabel("y (m)")
        path_ax.set_title(f"{rob.name}: path coloured by speed")
        legend_below(path_ax)
        if colorbar:
            cbar = axes_colorbar(path_ax, lc, "speed (m/s)")

    color = robot_color(r)
    x, y = drivable_xy(profile)
    label = f"v(s), period {profile.period:.4g} s"
    if profile.limited:
        # The largest acceleration/braking the motion uses, against the strictest limits.
        acc = np.asarray(profile.max_accel, dtype=np.float64)
        dec = np.asarray(profile.max_decel, dtype=np.float64)
        a_lim = float(np.min(acc)) if np.isfinite(acc).any() else float("inf")
        d_lim = float(np.min(dec)) if np.isfinite(dec).any() else float("inf")
        used = max(profile.peak_accel, profile.peak_decel)
        label += f", |a| ≤ {used:.2g} m/s² (limit {min(a_lim, d_lim):.2g})"
    (speed_line,) = speed_ax.plot(x, y, color=color, lw=2, label=label)
    lb = np.asarray(limits.breakpoints, dtype=np.float64)
    xl, yl = step_xy(lb, limits.v_min)
    (vmin_line,) = speed_ax.plot(xl, yl, color="0.35", ls="--", lw=1.2, label="v_min")
    xu, yu = step_xy(lb, limits.v_max)
    (vmax_line,) = speed_ax.plot(xu, yu, color="0.35", ls=":", lw=1.5, label="v_max")
    speed_ax.set_xlim(0.0, float(rob.path.length))
    top = max(vmax_all, float(np.max(profile.profile.speed)))
    speed_ax.set_ylim(0.0, 1.3 * top)
    speed_ax.set_xlabel("arc length s (m)")
    speed_ax.set_ylabel("speed (m/s)")
    speed_ax.set_title(f"{rob.name}: speed along the path")
    # In the headroom above v_max, never over the curve near v_min.
    speed_ax.legend(loc="upper center", ncols=3, fontsize="small", framealpha=0.9)
    return SpeedArtists(path_ax, speed_ax, lc, speed_line, vmin_line, vmax_line, cbar)
