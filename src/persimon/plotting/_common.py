"""Shared helpers of the figure functions: lazy matplotlib, axes creation, robot colours.

matplotlib is imported inside the functions, never at module import, so that ``import
persimon`` works (and stays fast) where no plotting is wanted. Figures are built on
:class:`matplotlib.figure.Figure` directly rather than through ``pyplot``: no global state, no
GUI backend, so every function works headless.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.errors import InputError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "FIELD_CMAP",
    "PRODUCTION_CMAP",
    "SPEED_CMAP",
    "as_points",
    "axes_colorbar",
    "figure_to_png",
    "grid_marker_area",
    "new_axes",
    "point_marker_areas",
    "robot_color",
    "set_equal_limits",
]

#: Colour maps with monotone lightness, so colour order equals value order in print and for
#: colour-blind readers.
PRODUCTION_CMAP = "viridis"
SPEED_CMAP = "plasma"
FIELD_CMAP = "magma"

# Tableau 10 without its grey and olive: distinct robot colours that stay readable over the
# viridis production map.
_ROBOT_COLORS = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
)


def robot_color(r: int) -> str:
    """Hex colour of robot ``r`` (the same robot has the same colour in every figure).

    Examples
    --------
    >>> robot_color(0), robot_color(8)
    ('#1f77b4', '#1f77b4')
    """
    return _ROBOT_COLORS[r % len(_ROBOT_COLORS)]


def new_axes(
    ax: Axes | None = None,
    *,
    projection: str | None = None,
    figsize: tuple[float, float] = (6.4, 5.0),
) -> Axes:
    """Return ``ax``, or the axes of a new headless :class:`~matplotlib.figure.Figure`."""
    if ax is not None:
        return ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="compressed")
    if projection is None:
        return fig.add_subplot()
    return fig.add_subplot(projection=projection)


def figure_to_png(fig: Figure, *, dpi: float = 100) -> bytes:
    """Render ``fig`` with the Agg canvas and return the PNG bytes."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def as_points(values: ArrayLike, n: int, what: str) -> NDArray[np.float64]:
    """``values`` as a float64 array of shape (n,), or an :class:`InputError` naming ``what``."""
    a = np.asarray(values, dtype=np.float64)
    if a.shape != (n,):
        msg = (
            f"{what} must have one value per point, shape ({n},) (got shape {a.shape}); "
            "pass the field of the same scenario"
        )
        raise InputError(msg)
    return a


def set_equal_limits(ax: Any, xy: NDArray[np.float64], pad: float) -> None:
    """Equal aspect and limits that show every point in ``xy`` (K, 2) plus ``pad`` metres."""
    lo = xy.min(axis=0) - pad
    hi = xy.max(axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")


#: Largest side (pt) of a point's square (a few millimetres): sparse points stay dots.
MAX_SIDE_PT = 40.0
#: Squares that tile (spacing up to ``MAX_SIDE_PT``) are drawn this much (pt) wider than the
#: spacing: the renderer snaps every marker to whole pixels, and squares exactly as wide as
#: the spacing could leave a one-pixel white seam where the rounding falls short.
TILE_OVERLAP_PT = 1.0
#: Sparser points are squares of at most this fraction of their spacing, so the gaps
#: between them are plainly gaps (a square just under the spacing draws hairline seams,
#: boundaries in the map that are not in the data).
SPARSE_FILL = 0.8


def _square_side(spacing_pt: NDArray[np.float64]) -> NDArray[np.float64]:
    """Side (pt) of the square of a point ``spacing_pt`` from its neighbours (see above)."""
    tile = spacing_pt <= MAX_SIDE_PT
    side = np.where(tile, spacing_pt + TILE_OVERLAP_PT,
                    np.minimum(MAX_SIDE_PT, SPARSE_FILL * spacing_pt))
    return np.asarray(np.maximum(side, 1.0), dtype=np.float64)


def grid_marker_area(ax: Any, xy: NDArray[np.float64], fill: float = 1.0) -> float:
    """Marker area (pt²) at which square markers at ``xy`` (N, 2) about tile the axes.

    Uses the median nearest-neighbour spacing of the points and the axes' data limits and
    size after layout, so a sampled region looks like a map rather than a sprinkle of dots.
    Call it after the limits are set and everything else is on the figure (it runs the
    layout engine once).
    """
    if xy.shape[0] < 2:
        return 36.0
    spacing = float(np.median(_nearest_distances(xy)))
    side = _square_side(np.array([fill * spacing * _points_per_metre(ax)]))
    return float(side[0] ** 2)


def point_marker_areas(ax: Any, xy: NDArray[np.float64], fill: float = 1.0) -> NDArray[np.float64]:
    """Per-point marker areas (pt²): :func:`grid_marker_area`, but no larger for a point than
    its own nearest-neighbour distance allows, so points much closer together than the
    typical spacing (an irregular layout) do not hide each other. On a grid every point gets
    the same area as :func:`grid_marker_area`.
    """
    n = xy.shape[0]
    if n < 2:
        return np.full(n, 36.0)
    d = _nearest_distances(xy)
    side = _square_side(fill * np.minimum(d, float(np.median(d))) * _points_per_metre(ax))
    return np.asarray(side**2, dtype=np.float64)


def _nearest_distances(xy: NDArray[np.float64]) -> NDArray[np.float64]:
    from scipy.spatial import cKDTree

    d, _ = cKDTree(xy).query(xy, k=2)
    return np.asarray(d[:, 1], dtype=np.float64)


def _points_per_metre(ax: Any) -> float:
    # Run the layout engine (constrained layout moves the axes for labels and colour bars)
    # so that the axes box below is the one that will be drawn.
    ax.figure.draw_without_rendering()
    fig_w, fig_h = ax.figure.get_size_inches()
    box = ax.get_position()
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    # Equal aspect: the tighter of the two directions sets the scale (points per metre).
    return float(min(box.width * fig_w * 72 / abs(x1 - x0),
                     box.height * fig_h * 72 / abs(y1 - y0)))


def axes_colorbar(ax: Any, mappable: Any, label: str) -> Any:
    """A colour bar exactly as tall as ``ax``'s drawn box, just right of it.

    ``figure.colorbar(ax=...)`` steals a slot as tall as the axes' layout cell; an
    equal-aspect map is shorter than its cell, so the bar would overhang it. An inset axes
    follows the box the aspect leaves, and constrained layout makes room for its labels.
    """
    cax = ax.inset_axes((1.03, 0.0, 0.045, 1.0))
    return ax.figure.colorbar(mappable, cax=cax, label=label)


def legend_below(ax: Any, **kwargs: Any) -> Any:
    """A frameless legend centred under ``ax``, below its tick labels and x label.

    An anchor in axes fractions (``(0.5, -0.11)``) lands on the x label whenever the
    axes are short (an equal-aspect map in a wide cell). The offset here is in points,
    from the font sizes and pads the axis really uses, so it holds at any aspect and dpi.
    """
    from matplotlib.transforms import offset_copy

    tick = ax.xaxis.get_major_ticks()[0] if ax.xaxis.get_major_ticks() else None
    size = tick.tick1line.get_markersize() if tick is not None else 3.5
    pad = tick.get_pad() if tick is not None else 3.5
    tick_font = tick.label1.get_size() if tick is not None else 10.0
    label = ax.xaxis.label
    drop = size + pad + 1.2 * tick_font + ax.xaxis.labelpad + 1.2 * label.get_size() + 2.0
    anchor = offset_copy(ax.transAxes, fig=ax.figure, y=-drop, units="points")
    opts: dict[str, Any] = {"loc": "upper center", "fontsize": "small", "frameon": False}
    opts.update(kwargs)
    return ax.legend(bbox_to_anchor=(0.5, 0.0), bbox_transform=anchor, **opts)
