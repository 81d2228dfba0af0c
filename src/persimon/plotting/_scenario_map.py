"""The scenario map: points coloured by production, robot paths, footprints, collision zones."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from persimon.plotting._common import (
    PRODUCTION_CMAP,
    axes_colorbar,
    legend_below,
    new_axes,
    point_marker_areas,
    robot_color,
    set_equal_limits,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.collections import PathCollection
    from matplotlib.colorbar import Colorbar
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

__all__ = ["ScenarioMapArtists", "plot_scenario"]


@dataclass(frozen=True)
class ScenarioMapArtists:
    """What :func:`plot_scenario` drew.

    Attributes
    ----------
    ax : Axes
        The axes drawn into.
    points : PathCollection
        One marker per point of interest; its array is the production rate (field units/s).
    paths : tuple of Line2D
        The closed path of each robot, in robot order (closed: the first vertex is repeated).
    footprints : tuple of Circle
        Each robot's footprint disk at its start position.
    zones : tuple of Line2D
        The stretch of path each collision zone occupies, one line per zone member, then the
        stop points (markers), when zones are given.
    colorbar : Colorbar or None
        The production colour bar.
    marks : tuple of Line2D
        The uncovered (red ×) and binding (white ring) markers, in that order, when given.
    """

    ax: Axes
    points: PathCollection
    paths: tuple[Line2D, ...]
    footprints: tuple[Circle, ...]
    zones: tuple[Line2D, ...]
    colorbar: Colorbar | None
    marks: tuple[Line2D, ...] = ()


def _closed(vertices: np.ndarray) -> np.ndarray:
    return np.vstack([vertices, vertices[:1]])


def _stretch(path: Any, start: float, end: float, n: int = 60) -> np.ndarray:
    """Points of ``path`` from arc length ``start`` to ``end`` (wrapping across 0 if needed)."""
    L = float(path.length)
    if end < start:
        end += L
    return np.asarray(path.point_at(np.linspace(start, end, n)), dtype=np.float64)


def plot_scenario(
    scenario: Any,
    ax: Axes | None = None,
    *,
    zones: Any = None,
    colorbar: bool = True,
    point_size: float | None = None,
    uncovered: Any = None,
    binding: Any = None,
) -> ScenarioMapArtists:
    """Draw the scenario: points coloured by production, paths, footprints and zones.

    Parameters
    ----------
    scenario : Scenario
        Uses ``points.xy (N, 2)`` in metres, ``points.production (N,)`` in field units/s and,
        per robot, ``name``, ``path`` (a ``ClosedPath``), ``footprint_radius`` (m), ``start`` (m).
    ax : Axes, optional
        Axes to draw into; a new headless figure when omitted.
    zones : sequence of Zone, optional
        Collision zones (``persimon.avoidance.find_zones``). Each has ``members``, each member
        with the robot ``name``, the ``entry`` and ``exit`` arc lengths (m) and the ``stop``
        arc length (m) before the entry.
    colorbar : bool
        Add a production colour bar.
    point_size : float, optional
        Marker area in pt²; by default the markers about tile the region.
    uncovered : array_like of int, optional
        Points no robot covers (``persimon.planning.check_design``): a red × on each.
    binding : array_like of int, optional
        Binding points of a solution: a white ring on each.

    Returns
    -------
    ScenarioMapArtists
    """
    from matplotlib.patches import Circle

    ax = new_axes(ax)
    xy = np.asarray(scenario.points.xy, dtype=np.float64)
    production = np.asarray(scenario.points.production, dtype=np.float64)
    points = ax.scatter(
        xy[:, 0],
        xy[:, 1],
        c=production,
        s=36.0,
        cmap=PRODUCTION_CMAP,
        marker="s",
        linewidths=0,
        zorder=1,
    )
    cbar = None
    if colorbar:
        cbar = axes_colorbar(ax, points, "production (field units/s)")

    paths: list[Line2D] = []
    footprints: list[Circle] = []
    extent = [xy]
    for r, robot in enumerate(scenario.robots):
        color = robot_color(r)
        v = _closed(np.asarray(robot.path.vertices, dtype=np.float64))
        extent.append(v)
        (line,) = ax.plot(v[:, 0], v[:, 1], color=color, lw=2, label=robot.name, zorder=3)
        paths.append(line)
        start = float(getattr(robot, "start", 0.0))
        c = np.asarray(robot.path.point_at(start), dtype=np.float64)
        rho = float(robot.footprint_radius)
        disk = Circle(tuple(c), rho, facecolor=color, edgecolor=color, alpha=0.35, lw=1.5, zorder=4)
        ax.add_patch(disk)
        footprints.append(disk)
        extent.append(np.array([c - rho, c + rho]))
        ax.plot(*c, marker="o", color=color, mec="white", ms=7, zorder=5)

    zone_lines: list[Line2D] = []
    if zones is not None:
        by_name = {robot.name: robot for robot in scenario.robots}
        for z, zone in enumerate(zones):
            for member in zone.members:
                robot = by_name.get(member.name)
                if robot is None:
                    continue
                seg = _stretch(robot.path, float(member.entry), float(member.exit))
                (zl,) = ax.plot(
                    seg[:, 0],
                    seg[:, 1],
                    color="black",
                    lw=7,
                    alpha=0.55,
                    solid_capstyle="butt",
                    # Over the paths (zorder 3) and the footprints (4): a zone drawn below
                    # its own path or a footprint disk is hidden by them.
                    zorder=4.5,
                    label="collision zone" if z == 0 and not zone_lines else None,
                )
                zone_lines.append(zl)
                sp = np.asarray(robot.path.point_at(float(member.stop)), dtype=np.float64)
                (sm,) = ax.plot(*sp, marker="X", color="black", ms=8, zorder=6, ls="none")
                zone_lines.append(sm)

    from matplotlib import patheffects

    marks: list[Line2D] = []
    styles: list[tuple[Any, dict[str, Any], str]] = [
        (uncovered, {"marker": "x", "color": "#d62728", "ms": 9, "mew": 2.2}, "uncovered"),
        # A white ring with a dark rim: visible on dark and light production alike, and in
        # the legend (on white), where a white ring alone would show nothing.
        (binding, {"marker": "o", "mfc": "none", "mec": "white", "ms": 8, "mew": 1.5,
                   "path_effects": [patheffects.withStroke(linewidth=2.6, foreground="0.15")]},
         "binding"),
    ]
    for idx, style, label in styles:
        if idx is None or np.size(idx) == 0:
            continue
        k = np.asarray(idx, dtype=np.intp).ravel()
        (mk,) = ax.plot(xy[k, 0], xy[k, 1], ls="none", zorder=7,
                        label=f"{label} ({k.size})", **style)
        marks.append(mk)
    set_equal_limits(ax, np.vstack(extent), pad=0.05 * float(np.ptp(np.vstack(extent))) + 1e-9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Scenario: production, paths and footprints")
    # Below the map, never over the points and paths it explains.
    legend_below(ax, ncols=4)
    # Last: the squares are sized for the axes box the labels and legend leave.
    points.set_sizes([point_size] if point_size is not None else point_marker_areas(ax, xy))
    return ScenarioMapArtists(
        ax, points, tuple(paths), tuple(footprints), tuple(zone_lines), cbar, tuple(marks)
    )
