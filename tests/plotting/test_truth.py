"""The figures tell the truth: colours kept, exact peaks named, layout that hides nothing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .conftest import render

GREEN = np.array([44, 160, 44])  # the snapshot circles' face colour, #2ca02c


def _near(img: np.ndarray, rgb: np.ndarray, tol: float = 40.0) -> int:
    return int(np.count_nonzero(np.linalg.norm(img[..., :3].astype(float) - rgb, axis=-1) < tol))


def test_gif_keeps_the_green_of_a_run_that_starts_from_zero(
    scenario: Any, simulations: Any, tmp_path: Path
) -> None:
    """From a zero field the first frame has no circles; green must survive the palette."""
    from PIL import Image

    from persimon.plotting import animate

    opt = simulations[0]
    frames = animate(scenario, opt, tmp_path / "a.gif", n_frames=None, dpi=60, progress=False)
    assert float(np.max(opt.snapshots[0])) == 0.0  # the premise: an empty first frame
    last = frames.images[-1]
    # Circles at alpha 0.8 over white: 0.8 * green + 0.2 * 255.
    blended = 0.8 * GREEN + 0.2 * 255
    want = _near(last, blended)
    assert want > 30
    with Image.open(tmp_path / "a.gif") as gif:
        gif.seek(gif.n_frames - 1)
        got = np.asarray(gif.convert("RGB"))
    assert _near(got, blended) >= 0.9 * want


def test_frames_are_evenly_spaced_when_fewer_than_the_snapshots(
    scenario: Any, simulations: Any
) -> None:
    from persimon.plotting import render_frames

    opt = simulations[0]  # 13 evenly spaced snapshots; 5 of them cannot be evenly picked
    fr = render_frames(scenario, opt, n_frames=5, dpi=30, progress=False)
    steps = np.diff(fr.times)
    np.testing.assert_allclose(steps, steps[0], rtol=1e-9)
    assert fr.times[0] == opt.snapshot_times[0]
    assert fr.times[-1] == opt.snapshot_times[-1]


def test_max_field_marks_the_exact_peak(simulations: Any) -> None:
    from persimon.plotting import plot_max_field

    opt, con = simulations
    art = plot_max_field(opt, con)
    render(art.ax.figure)
    peaks = [ln for ln in art.ax.get_lines() if ln.get_marker() == "v"]
    assert len(peaks) == 2
    for marker, sim in zip(peaks, (opt, con), strict=True):
        x, y = marker.get_data()
        assert float(y[0]) == sim.peak_field
        i = int(np.argmax(sim.peak_per_point))
        assert float(x[0]) == float(sim.peak_time[i])
    # The legend sits above every curve: the data under its box are below its bottom.
    fig = art.ax.figure
    box = art.ax.get_legend().get_window_extent(fig.canvas.get_renderer())
    for line in art.lines:
        pix = art.ax.transData.transform(line.get_xydata())
        inside = (pix[:, 0] > box.x0) & (pix[:, 0] < box.x1) & (pix[:, 1] > box.y0)
        assert not inside.any()


def test_slack_noise_is_not_coloured(scenario: Any, solution: Any) -> None:
    import dataclasses

    from persimon.plotting import plot_slack

    m = float(solution.stability_margin)
    n = len(scenario.points.xy)
    noisy = np.full(n, m) + np.linspace(-1, 1, n) * 1e-16
    sol = dataclasses.replace(solution, slack=noisy)
    art = plot_slack(scenario, sol)
    render(art.ax.figure)
    assert np.all(np.asarray(art.points.get_array()) == m)
    lo, hi = art.points.get_clim()
    assert lo < m < hi
    assert hi - lo >= abs(m) * 0.99
    assert art.colorbar is not None
    ticks = [t for t in art.colorbar.get_ticks() if lo <= t <= hi]
    assert len(ticks) >= 3


def test_slack_above_rounding_is_kept_and_binding_points_snap(scenario: Any, solution: Any) -> None:
    """Only float64 rounding (64 ε · cells · scale, far below 1e-9 here) is snapped.

    A point 1e-9 above the margin is a real difference (the old display snap, 1e-6
    relative, hid it); a binding point 1e-11 off (the verifier's tie) is shown at the margin.
    """
    import dataclasses

    from persimon.plotting import plot_slack

    m = float(solution.stability_margin)
    n = len(scenario.points.xy)
    slack = np.full(n, m + 1.0)
    slack[0] = m + 1e-9
    slack[1] = m + 1e-11
    sol = dataclasses.replace(solution, slack=slack, binding=np.array([1]))
    art = plot_slack(scenario, sol)
    shown = np.asarray(art.points.get_array())
    assert shown[1] == m
    assert shown[0] == m + 1e-9
    assert np.all(shown[2:] == m + 1.0)


def test_map_colorbar_as_tall_as_the_map_and_zones_over_paths(scenario: Any) -> None:
    from types import SimpleNamespace as Ns

    from persimon.plotting import plot_scenario

    zone = Ns(members=[Ns(name="left", entry=0.0, exit=1.0, stop=3.0)])
    art = plot_scenario(scenario, zones=[zone])
    render(art.ax.figure)
    assert art.colorbar is not None
    ax_box = art.ax.get_position()
    cb_box = art.colorbar.ax.get_position()
    assert abs(cb_box.height - ax_box.height) < 1e-6
    assert abs(cb_box.y0 - ax_box.y0) < 1e-6
    assert min(z.get_zorder() for z in art.zones) > max(p.get_zorder() for p in art.paths)
    assert min(z.get_zorder() for z in art.zones) > max(f.get_zorder() for f in art.footprints)
    # The legend is outside the map.
    fig = art.ax.figure
    r = fig.canvas.get_renderer()
    leg = art.ax.get_legend().get_window_extent(r)
    assert leg.y1 <= art.ax.get_window_extent(r).y0
    # The y label is inside the figure (not clipped).
    lab = art.ax.yaxis.label.get_window_extent(r)
    assert lab.x0 >= 0


def test_speed_legend_is_off_the_curve(scenario: Any, solution: Any) -> None:
    from persimon.plotting import plot_speed_profile

    art = plot_speed_profile(scenario, solution, 0)
    fig = art.speed_ax.figure
    render(fig)
    box = art.speed_ax.get_legend().get_window_extent(fig.canvas.get_renderer())
    for line in (art.speed, art.v_min, art.v_max):
        pix = art.speed_ax.transData.transform(line.get_xydata())
        assert not ((pix[:, 0] > box.x0) & (pix[:, 0] < box.x1) & (pix[:, 1] > box.y0)
                    & (pix[:, 1] < box.y1)).any()
    # The speed colour bar is as tall as the equal-aspect map beside it.
    assert art.colorbar is not None
    assert art.path_ax is not None
    assert abs(art.colorbar.ax.get_position().height - art.path_ax.get_position().height) < 1e-6
    # The start marker is on this robot's own path, at its start.
    rob = scenario.robots[0]
    start = [ln for ln in art.path_ax.get_lines() if ln.get_label().startswith("start")]
    assert len(start) == 1
    np.testing.assert_allclose(
        np.ravel(start[0].get_xydata()), np.asarray(rob.path.point_at(rob.start)), atol=1e-12
    )


def test_snapshot_labels_stay_inside_the_axes(scenario: Any) -> None:
    from persimon.plotting import plot_field_snapshot

    # Robots at the top edge of the map: a label above them would run into the title.
    top = float(np.max(np.asarray(scenario.points.xy)[:, 1]))
    pos = np.array([[1.0, top + 0.6], [3.0, top + 0.6]])
    art = plot_field_snapshot(scenario, np.ones(len(scenario.points.xy)), pos)
    fig = art.ax.figure
    render(fig)
    r = fig.canvas.get_renderer()
    ax_box = art.ax.get_window_extent(r)
    for label in art.labels:
        assert label.get_window_extent(r).y1 <= ax_box.y1 + 0.5


def test_surface_leaves_empty_regions_empty_and_paths_on_the_floor() -> None:
    """An L-shaped room: no triangle may span the missing quadrant."""
    from persimon.plotting import plot_field_surface
    from persimon.scenario import scenario_from_dict

    xs, ys = np.meshgrid(np.arange(0.0, 4.01, 0.25), np.arange(0.0, 4.01, 0.25))
    xy = np.column_stack([xs.ravel(), ys.ravel()])
    xy = xy[~((xy[:, 0] > 2.0) & (xy[:, 1] > 2.0))]  # the room without its top-right quarter
    sc = scenario_from_dict({
        "points": {"xy": xy.tolist(), "production": 0.1},
        "robots": [{
            "name": "a", "path": {"circle": {"center": [1.0, 1.0], "radius": 0.5}},
            "footprint": {"radius": 0.5}, "consumption": 1.0,
            "speed": {"min": 0.1, "max": 1.0},
        }],
    })
    art = plot_field_surface(sc, np.ones(len(xy)))
    render(art.ax.figure)
    assert art.colorbar is not None
    tri = art.triangulation
    keep = ~tri.mask
    cx = xy[tri.triangles[keep]].mean(axis=1)
    # Grid spacing 0.25 m: a kept triangle's centroid is within a third of a cell of the room.
    assert not np.any((cx[:, 0] > 2.1) & (cx[:, 1] > 2.1))
    assert keep.sum() >= 0.9 * 2 * (16 * 16 - 8 * 8)  # the room itself is still drawn
    for line in (*art.paths, *art.footprints):
        z = np.asarray(line.get_data_3d()[2])
        assert np.all(z == 0.0)


def test_titles_labels_and_legends_stay_inside_the_figure(scenario: Any, solution: Any) -> None:
    from persimon.plotting import plot_scenario, plot_slack

    for art in (plot_scenario(scenario), plot_slack(scenario, solution)):
        fig = art.ax.figure
        render(fig)
        r = fig.canvas.get_renderer()
        box = fig.bbox
        for text in (art.ax.title, art.ax.xaxis.label, art.ax.yaxis.label):
            e = text.get_window_extent(r)
            inside = e.x0 >= box.x0 and e.y0 >= box.y0 and e.x1 <= box.x1 and e.y1 <= box.y1
            assert inside, text.get_text()
        leg = art.ax.get_legend()
        if leg is not None:
            e = leg.get_window_extent(r)
            assert e.y0 >= box.y0
            assert e.y1 <= art.ax.get_window_extent(r).y0
            # Below the x label and the tick labels, never over them (a wide, short map).
            assert e.y1 <= art.ax.xaxis.label.get_window_extent(r).y0
            assert e.y1 <= art.ax.xaxis.get_tightbbox(r).y0 + 1e-6


def test_speed_map_legend_below_its_x_label(scenario: Any, solution: Any) -> None:
    """The path-coloured map's legend ('start') sits under its x label, not on it."""
    from matplotlib.figure import Figure

    from persimon.plotting import plot_speed_profile

    fig = Figure(figsize=(11.0, 4.0), layout="constrained")
    axes = fig.subplots(1, 2, width_ratios=[1.0, 1.4])
    name = scenario.robots[0].name
    art = plot_speed_profile(scenario, solution, name, (axes[0], axes[1]))
    render(fig)
    r = fig.canvas.get_renderer()
    assert art.path_ax is not None
    leg = art.path_ax.get_legend().get_window_extent(r)
    assert leg.y1 <= art.path_ax.xaxis.label.get_window_extent(r).y0
    assert leg.y0 >= fig.bbox.y0
