"""The field itself: a 3-D surface with the robots on it, and snapshots with sized circles."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.errors import InputError
from persimon.plotting._common import (
    FIELD_CMAP,
    as_points,
    grid_marker_area,
    new_axes,
    robot_color,
    set_equal_limits,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.collections import PathCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle
    from matplotlib.text import Text

__all__ = [
    "CIRCLE_MAX_AREA",
    "SnapshotArtists",
    "SurfaceArtists",
    "field_marker_area",
    "plot_field_snapshot",
    "plot_field_surface",
]

FloatArray = NDArray[np.float64]

#: Marker area (pt²) of a point whose field equals the reference (largest) value.
CIRCLE_MAX_AREA = 120.0


def field_marker_area(
    field: ArrayLike, reference: float, max_area: float = CIRCLE_MAX_AREA
) -> FloatArray:
    """Marker areas proportional to the field: ``max_area * field / reference`` (pt²).

    A zero field gives a zero-area (invisible) marker, as in the paper's snapshots where the
    circle size is proportional to ``Z(q, t)``.

    Examples
    --------
    >>> field_marker_area([0.0, 1.0, 2.0], reference=2.0, max_area=100.0).tolist()
    [0.0, 50.0, 100.0]
    """
    z = np.clip(np.asarray(field, dtype=np.float64), 0.0, None)
    ref = float(reference) if reference > 0 else 1.0
    return max_area * z / ref


def _positions(scenario: Any, positions: ArrayLike | None) -> FloatArray:
    n_robots = len(scenario.robots)
    if positions is None:
        return np.array(
            [np.asarray(r.path.point_at(float(getattr(r, "start", 0.0)))) for r in scenario.robots],
            dtype=np.float64,
        ).reshape(n_robots, 2)
    pos = np.asarray(positions, dtype=np.float64)
    if pos.shape != (n_robots, 2):
        msg = (
            f"positions must be one (x, y) per robot, shape ({n_robots}, 2) (got shape {pos.shape})"
        )
        raise InputError(msg)
    return pos


@dataclass(frozen=True)
class SurfaceArtists:
    """What :func:`plot_field_surface` drew.

    Attributes
    ----------
    ax : Axes3D
    surface : Poly3DCollection
        The triangulated field surface over the points (z = field, field units).
    paths : tuple of Line3D
        Each robot's path on the floor (z = 0).
    robots : tuple of Line3D
        One marker per robot at its position, on the surface.
    footprints : tuple of Line3D
        Each robot's footprint circle on the floor.
    colorbar : Colorbar
        The field colour bar.
    triangulation : Triangulation
        The triangles drawn (masked ones are not: slivers and those bridging empty regions).
    """

    ax: Any
    surface: Any
    paths: tuple[Any, ...]
    robots: tuple[Any, ...]
    footprints: tuple[Any, ...]
    colorbar: Any = None
    triangulation: Any = None


def plot_field_surface(
    scenario: Any,
    field: ArrayLike,
    positions: ArrayLike | None = None,
    ax: Any = None,
    *,
    title: str | None = None,
    zmax: float | None = None,
) -> SurfaceArtists:
    """The field as a surface over the region, with the robots and their paths (the seed's Fig. 1).

    Parameters
    ----------
    scenario : Scenario
        Uses ``points.xy (N, 2)`` (m) and the robots' paths and footprint radii.
    field : array_like, shape (N,)
        Field value at each point (field units).
    positions : array_like, shape (R, 2), optional
        Robot positions in metres; the start positions by default.
    ax : Axes3D, optional
        A 3-D axes; a new headless figure when omitted.
    title : str, optional
    zmax : float, optional
        Upper z limit (field units), to keep several surfaces on one height scale; the
        colours always span this field's own range, so its shape stays readable.

    Returns
    -------
    SurfaceArtists
    """
    from matplotlib.tri import Triangulation
    from scipy.interpolate import LinearNDInterpolator

    xy = np.asarray(scenario.points.xy, dtype=np.float64)
    z = as_points(field, xy.shape[0], "field")
    if xy.shape[0] < 3:
        msg = f"a field surface needs at least 3 points (got {xy.shape[0]})"
        raise InputError(msg)
    pos = _positions(scenario, positions)
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7.5, 5.6), layout="constrained")
        # Painter's order by zorder, not by depth: the robots and paths drawn on the surface
        # would otherwise vanish behind it from most view angles.
        ax = fig.add_subplot(projection="3d", computed_zorder=False)
    tri = Triangulation(xy[:, 0], xy[:, 1])
    # A regular grid makes Delaunay emit slivers of zero area along straight borders; they
    # draw as nothing but upset shading, so mask them.
    a, b, c = (xy[tri.triangles[:, k]] for k in range(3))
    area = 0.5 * np.abs(
        (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    )
    # Triangles with an edge much longer than the point spacing bridge a region with no
    # points (a hole, the inside of an L); drawing them would invent a field there.
    edges = np.stack([np.hypot(*(a - b).T), np.hypot(*(b - c).T), np.hypot(*(c - a).T)])
    from scipy.spatial import cKDTree

    nn = float(np.median(cKDTree(xy).query(xy, k=2)[0][:, 1]))
    long_edge = edges.max(axis=0) > 2.5 * nn
    tri.set_mask((area <= 1e-9 * float(np.max(area))) | long_edge)
    top = float(zmax) if zmax is not None else max(float(z.max()), 1e-12)
    surface = ax.plot_trisurf(
        tri,
        z,
        cmap=FIELD_CMAP,
        linewidth=0,
        antialiased=False,
        alpha=0.9,
        vmin=0.0,
        vmax=max(float(z.max()), 1e-12),
        zorder=1,
    )
    # The same piecewise-linear surface, evaluated off the points (0 outside their hull),
    # for the robot markers only: paths and footprints lie on the floor (z = 0), where a
    # line following a steep field would draw as spikes.
    interp = LinearNDInterpolator(xy, z, fill_value=0.0)

    def on_surface(p: FloatArray) -> FloatArray:
        return np.asarray(interp(p), dtype=np.float64).ravel() + 0.01 * top

    def on_floor(p: FloatArray) -> FloatArray:
        return np.zeros(p.shape[0])

    paths, robots, footprints = [], [], []
    theta = np.linspace(0.0, 2 * np.pi, 60)
    for r, robot in enumerate(scenario.robots):
        color = robot_color(r)
        L = float(robot.path.length)
        v = np.asarray(robot.path.point_at(np.linspace(0.0, L, 400)), dtype=np.float64)
        (pl,) = ax.plot(
            v[:, 0], v[:, 1], on_floor(v), color=color, lw=1.8, label=robot.name, zorder=3
        )
        paths.append(pl)
        rho = float(robot.footprint_radius)
        ring = pos[r] + rho * np.column_stack([np.cos(theta), np.sin(theta)])
        (fp,) = ax.plot(ring[:, 0], ring[:, 1], on_floor(ring), color=color, lw=2.2, zorder=4)
        footprints.append(fp)
        (rm,) = ax.plot(
            [pos[r, 0]],
            [pos[r, 1]],
            on_surface(pos[r : r + 1]),
            marker="o",
            ms=9,
            color=color,
            mec="black",
            ls="none",
            zorder=5,
        )
        robots.append(rm)
    what = field_word(scenario)
    cbar = ax.figure.colorbar(surface, ax=ax, shrink=0.55, pad=0.08, label=what)
    ax.set_zlim(0.0, 1.05 * top)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel(what)
    ax.set_title(title if title is not None else
                 "Variance field" if what == "variance" else "Accumulation field")
    ax.legend(loc="upper left", fontsize="small")
    return SurfaceArtists(ax, surface, tuple(paths), tuple(robots), tuple(footprints), cbar, tri)


@dataclass(frozen=True)
class SnapshotArtists:
    """What :func:`plot_field_snapshot` drew, with :meth:`update` to redraw another instant.

    Attributes
    ----------
    ax : Axes
    points : PathCollection
        One green circle per point, area proportional to the field (``get_sizes()``, pt²).
    paths : tuple of Line2D
    footprints : tuple of Circle
        Footprint disks at the robot positions; hollow and dashed while a robot waits.
    labels : tuple of Text
        Per-robot label, ``"<name> waiting"`` while it waits, else the name.
    time : Text
        The time stamp.
    reference : float
        Field value drawn at ``max_area``.
    max_area : float
        Marker area (pt²) of a point whose field equals ``reference``.
    """

    ax: Axes
    points: PathCollection
    paths: tuple[Line2D, ...]
    footprints: tuple[Circle, ...]
    labels: tuple[Text, ...]
    time: Text
    reference: float
    names: tuple[str, ...]
    max_area: float = CIRCLE_MAX_AREA

    def update(
        self,
        field: ArrayLike,
        positions: ArrayLike,
        time: float | None = None,
        waiting: Sequence[bool] | None = None,
    ) -> None:
        """Move the robots and resize the circles to show another instant (for animations)."""
        z = as_points(field, int(np.shape(self.points.get_offsets())[0]), "field")
        self.points.set_sizes(field_marker_area(z, self.reference, self.max_area))
        pos = np.asarray(positions, dtype=np.float64)
        wait = [False] * len(self.footprints) if waiting is None else list(waiting)
        for r, (disk, label) in enumerate(zip(self.footprints, self.labels, strict=True)):
            disk.set_center((float(pos[r, 0]), float(pos[r, 1])))
            color = robot_color(r)
            if wait[r]:
                disk.set_facecolor("none")
                disk.set_linestyle("--")
                disk.set_linewidth(2.5)
                label.set_text(f"{self.names[r]} waiting")
            else:
                # Translucent, so the circles of the points under the footprint stay visible.
                disk.set_facecolor((*_rgb(color), 0.45))
                disk.set_linestyle("-")
                disk.set_linewidth(1.5)
                label.set_text(self.names[r])
            rho = disk.get_radius()
            x, y = float(pos[r, 0]), float(pos[r, 1])
            # Above the disk, unless that leaves the axes (the label would sit on the title):
            # then below it.
            if y + 1.15 * rho + 0.04 * np.ptp(self.ax.get_ylim()) > max(self.ax.get_ylim()):
                label.set_position((x, y - 1.15 * rho))
                label.set_verticalalignment("top")
            else:
                label.set_position((x, y + 1.15 * rho))
                label.set_verticalalignment("bottom")
        self.time.set_text("" if time is None else f"t = {time:.1f} s")


def plot_field_snapshot(
    scenario: Any,
    field: ArrayLike,
    positions: ArrayLike | None = None,
    ax: Axes | None = None,
    *,
    time: float | None = None,
    waiting: Sequence[bool] | None = None,
    reference: float | None = None,
    max_area: float | None = None,
) -> SnapshotArtists:
    """Points as green circles sized by the field, robots as footprint disks (the seed's Fig. 3).

    Parameters
    ----------
    scenario : Scenario
    field : array_like, shape (N,)
        Field value at each point (field units).
    positions : array_like, shape (R, 2), optional
        Robot positions in metres; start positions by default.
    ax : Axes, optional
    time : float, optional
        Time stamp to print (s).
    waiting : sequence of bool, shape (R,), optional
        Robots stopped by the collision supervisor: drawn hollow and labelled "waiting".
    reference : float, optional
        Field value that gets the largest circle (default: the largest value of ``field``);
        fix it across frames so that sizes are comparable in an animation.
    max_area : float, optional
        Marker area (pt²) at ``reference``. By default :data:`CIRCLE_MAX_AREA`, or less on
        a dense grid: at most 2.5 times the area of a marker that tiles the grid, so that
        the largest circles are about 1.6 grid spacings across and neighbours stay apart.

    Returns
    -------
    SnapshotArtists
    """
    from matplotlib.patches import Circle

    xy = np.asarray(scenario.points.xy, dtype=np.float64)
    z = as_points(field, xy.shape[0], "field")
    pos = _positions(scenario, positions)
    ref = float(reference) if reference is not None else float(z.max())
    ref = ref if ref > 0 else 1.0
    ax = new_axes(ax, figsize=(6.0, 5.4))
    points = ax.scatter(
        xy[:, 0],
        xy[:, 1],
        s=field_marker_area(z, ref),
        facecolor="#2ca02c",
        edgecolor="#1a6b1a",
        linewidths=0.3,
        alpha=0.8,
        zorder=2,
    )
    paths, disks, labels = [], [], []
    extent = [xy]
    for r, robot in enumerate(scenario.robots):
        color = robot_color(r)
        v = np.asarray(robot.path.vertices, dtype=np.float64)
        extent.append(v)
        v = np.vstack([v, v[:1]])
        (pl,) = ax.plot(v[:, 0], v[:, 1], color=color, lw=1.5, zorder=1)
        paths.append(pl)
        disk = Circle(
            (float(pos[r, 0]), float(pos[r, 1])),
            float(robot.footprint_radius),
            facecolor=color,
            edgecolor=color,
            lw=1.5,
            zorder=3,
        )
        ax.add_patch(disk)
        disks.append(disk)
        labels.append(
            ax.text(
                0.0,
                0.0,
                robot.name,
                ha="center",
                va="bottom",
                fontsize=8,
                color=color,
                fontweight="bold",
                zorder=4,
            )
        )
    all_xy = np.vstack(extent)
    set_equal_limits(ax, all_xy, pad=0.06 * float(np.ptp(all_xy)) + 1e-9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    stamp = ax.text(
        0.02,
        0.98,
        "",
        transform=ax.transAxes,
        ha="left",
        va="top",
        fontsize=10,
        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"},
        zorder=5,
    )
    what = field_word(scenario)
    ax.set_title(f"{what.capitalize()}: circle area proportional to the {what}")
    if max_area is None:
        max_area = min(CIRCLE_MAX_AREA, 2.5 * grid_marker_area(ax, xy))
    artists = SnapshotArtists(
        ax,
        points,
        tuple(paths),
        tuple(disks),
        tuple(labels),
        stamp,
        ref,
        tuple(r.name for r in scenario.robots),
        float(max_area),
    )
    artists.update(z, pos, time, waiting)
    return artists


def _rgb(color: str) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    return to_rgb(color)


def field_word(scenario: Any) -> str:
    """What the points carry: ``variance`` for the Kalman field (theory §9), else ``field``."""
    fm = getattr(scenario, "field_model", None)
    return "variance" if fm is not None and fm.is_kalman else "field"
