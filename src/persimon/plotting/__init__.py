"""Figures and animations of scenarios, solutions and simulations.

Every function draws into a given matplotlib ``Axes`` (or a new headless
:class:`~matplotlib.figure.Figure` when none is given) and returns the artists it made, never
calling ``pyplot.show``. matplotlib is imported inside the functions, so ``import persimon``
does not import it.
"""

from persimon.plotting._animation import (
    ANIMATION_FORMATS,
    Frames,
    animate,
    ensure_snapshots,
    frame_times,
    render_frames,
    robot_states,
    write_animation,
)
from persimon.plotting._common import figure_to_png, robot_color
from persimon.plotting._field import (
    CIRCLE_MAX_AREA,
    SnapshotArtists,
    SurfaceArtists,
    field_marker_area,
    field_word,
    plot_field_snapshot,
    plot_field_surface,
)
from persimon.plotting._scenario_map import ScenarioMapArtists, plot_scenario
from persimon.plotting._series import MaxFieldArtists, SlackArtists, plot_max_field, plot_slack
from persimon.plotting._speed import SpeedArtists, plot_speed_profile, speed_segments, step_xy

#: Short alias used in docs/architecture.md.
plot_speed = plot_speed_profile

__all__ = [
    "ANIMATION_FORMATS",
    "CIRCLE_MAX_AREA",
    "Frames",
    "MaxFieldArtists",
    "ScenarioMapArtists",
    "SlackArtists",
    "SnapshotArtists",
    "SpeedArtists",
    "SurfaceArtists",
    "animate",
    "ensure_snapshots",
    "field_marker_area",
    "field_word",
    "figure_to_png",
    "frame_times",
    "plot_field_snapshot",
    "plot_field_surface",
    "plot_max_field",
    "plot_scenario",
    "plot_slack",
    "plot_speed",
    "plot_speed_profile",
    "render_frames",
    "robot_color",
    "robot_states",
    "speed_segments",
    "step_xy",
    "write_animation",
]
