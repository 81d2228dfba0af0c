"""Figures over time and over points: the maximum field, and the per-point slack."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from persimon.plotting._common import (
    as_points,
    legend_below,
    new_axes,
    point_marker_areas,
    set_equal_limits,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.collections import PathCollection
    from matplotlib.colorbar import Colorbar
    from matplotlib.lines import Line2D

__all__ = ["MaxFieldArtists", "SlackArtists", "plot_max_field", "plot_slack"]


@dataclass(frozen=True)
class MaxFieldArtists:
    """What :func:`plot_max_field` drew: one line per simulation, in argument order."""

    ax: Axes
    lines: tuple[Line2D, ...]


def plot_max_field(
    sim_optimal: Any,
    sim_constant: Any = None,
    ax: Axes | None = None,
    *,
    labels: tuple[str, str] = ("optimal speeds", "constant max speed"),
) -> MaxFieldArtists:
    """The largest field value over all points against time, optimal against constant speed.

    Parameters
    ----------
    sim_optimal : SimulationResult
        Uses ``times (S,)`` (s) and ``max_field (S,)`` (field units).
    sim_constant : SimulationResult, optional
        The same scenario at constant maximum speed, for comparison.
    ax : Axes, optional
    labels : (str, str)

    Returns
    -------
    MaxFieldArtists
        ``lines[k].get_xydata()`` is exactly ``(times, max_field)`` of simulation ``k``.
    """
    ax = new_axes(ax, figsize=(7.0, 4.0))
    lines = []
    styles = [("#1f77b4", "-"), ("#d62728", "--")]
    for sim, label, (color, ls) in zip((sim_optimal, sim_constant), labels, styles, strict=True):
        if sim is None:
            continue
        t = np.asarray(sim.times, dtype=np.float64)
        m = np.asarray(sim.max_field, dtype=np.float64)
        # The line joins exact values at the sample times; the run's true peak (between
        # samples, tracked by the simulator at every event) can be higher. Name both.
        peak = float(sim.peak_field)
        sampled = float(np.max(m))
        text = f"peak {peak:.4g}"
        if sampled < peak * (1 - 5e-4):
            text += f"; samples reach {sampled:.4g}"
        (line,) = ax.plot(t, m, color=color, ls=ls, lw=1.6, label=f"{label} ({text})")
        lines.append(line)
        when = _peak_time(sim)
        if when is not None:
            ax.plot(
                [when], [peak], marker="v", color=color, ms=7, ls="none", zorder=4,
                clip_on=False,
            )
    # The Kalman model's field is a variance (theory §9): say so on the same figure.
    what = "variance" if getattr(sim_optimal, "metadata", {}).get("field") == "kalman" else "field"
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"max {what} over points")
    ax.set_ylim(bottom=0.0)
    ax.set_xlim(left=0.0)
    ax.grid(alpha=0.3)
    ax.set_title(f"Largest {what} value over time (▼ the exact peak)")
    ax.set_ylim(top=1.22 * max([float(s.peak_field) for s in (sim_optimal, sim_constant)
                               if s is not None] + [1e-12]))
    # Above the curves, in the headroom the limits leave, never over them.
    ax.legend(loc="upper left", fontsize="small", ncols=2, framealpha=0.9)
    return MaxFieldArtists(ax, tuple(lines))


def _peak_time(sim: Any) -> float | None:
    """A time (s) at which the run reaches ``peak_field`` (from ``peak_time`` per point)."""
    pt = getattr(sim, "peak_time", None)
    ppp = getattr(sim, "peak_per_point", None)
    if pt is None or ppp is None or np.size(ppp) == 0 or np.size(pt) != np.size(ppp):
        return None
    return float(np.asarray(pt)[int(np.argmax(np.asarray(ppp)))])


@dataclass(frozen=True)
class SlackArtists:
    """What :func:`plot_slack` drew.

    Attributes
    ----------
    ax : Axes
    points : PathCollection
        One marker per point; ``get_array()`` is the slack (field units/s).
    binding : PathCollection or None
        Rings around the binding points (slack equal to the margin).
    colorbar : Colorbar or None
    """

    ax: Axes
    points: PathCollection
    binding: PathCollection | None
    colorbar: Colorbar | None


def plot_slack(
    scenario: Any,
    solution: Any,
    ax: Axes | None = None,
    *,
    colorbar: bool = True,
) -> SlackArtists:
    """Map of the tolerable production error per point, ``Σ_r c_r τ_r / T_r − p``.

    Parameters
    ----------
    scenario : Scenario
        Uses ``points.xy (N, 2)`` (m) and the robot paths.
    solution : Solution
        Uses ``slack (N,)`` (field units/s), ``binding`` (indices of the points where the
        slack equals the margin) and ``stability_margin``.
    ax : Axes, optional
    colorbar : bool

    Returns
    -------
    SlackArtists
    """
    ax = new_axes(ax, figsize=(6.4, 5.0))
    xy = np.asarray(scenario.points.xy, dtype=np.float64)
    slack = as_points(solution.slack, xy.shape[0], "solution.slack")
    margin = float(solution.stability_margin)
    # The binding points are those the verification found tied with the margin (within the
    # allowance derived from HiGHS's tolerances); they and differences below the float64
    # rounding floor are shown at the margin, so 1e-16 noise is not stretched over the map.
    from persimon.controllers._tolerance import scenario_rounding_floor

    tol = scenario_rounding_floor(scenario, [r.profile for r in solution.robots])
    slack = np.where(np.abs(slack - margin) <= tol, margin, slack)
    bind = np.asarray(getattr(solution, "binding", ()), dtype=np.intp)
    bind = bind[(bind >= 0) & (bind < slack.size)]
    slack[bind] = margin
    lo, hi = float(np.min(slack)), float(np.max(slack))
    if hi - lo <= tol:
        # One value everywhere: centre it on a readable scale instead of a zero-width one.
        half = 0.5 * max(abs(margin), tol, 1e-12)
        lo, hi = margin - half, margin + half
    pts = ax.scatter(
        xy[:, 0], xy[:, 1], c=slack, s=36.0, cmap="cividis", marker="s", linewidths=0, zorder=1,
        vmin=lo, vmax=hi,
    )
    cbar = None
    if colorbar:
        from persimon.plotting._common import axes_colorbar

        cbar = axes_colorbar(ax, pts, "slack (field units/s)")
    extent = [xy]
    for robot in scenario.robots:
        v = np.asarray(robot.path.vertices, dtype=np.float64)
        extent.append(v)
        v = np.vstack([v, v[:1]])
        ax.plot(v[:, 0], v[:, 1], color="white", lw=1.0, alpha=0.8, zorder=2)
    all_xy = np.vstack(extent)
    set_equal_limits(ax, all_xy, pad=0.05 * float(np.ptp(all_xy)) + 1e-9)
    ax.set_title(f"Slack per point (margin B = {margin:.4g} field units/s)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    # After the labels: the squares are sized for the axes box they leave. The legend below
    # comes last (it shows the rings, sized from the squares) and shrinks the box a little:
    # tiled squares then overlap slightly more, so no seam opens.
    areas = point_marker_areas(ax, xy)
    pts.set_sizes(areas)
    binding_idx = np.asarray(getattr(solution, "binding", ()), dtype=np.intp).ravel()
    ring = None
    if binding_idx.size:
        ring = ax.scatter(
            xy[binding_idx, 0],
            xy[binding_idx, 1],
            s=2.2 * areas[binding_idx],
            facecolor="none",
            edgecolor="#d62728",
            linewidths=1.2,
            zorder=3,
            label=f"binding points ({binding_idx.size})",
        )
    if ring is not None:
        # Below the map: inside it the legend would hide binding points at the edge.
        legend_below(ax)
    return SlackArtists(ax, pts, ring, cbar)
