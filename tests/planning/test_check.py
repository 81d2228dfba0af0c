"""``persimon check`` and ``check_design``: findings against hand-derived geometry."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from typer.testing import CliRunner

from persimon.cli import app
from persimon.planning import check_design
from persimon.scenario import scenario_from_dict

# One robot on a circle of radius 1 m around (2, 2) with a 0.5 m footprint covers the
# annulus 0.5 <= d <= 1.5 around the centre; the 5 x 5 grid (spacing 1 m) has 4 points at
# d = 1 and 4 at d = sqrt(2) inside it, so 25 - 8 = 17 points are never covered.
RING: dict[str, Any] = {
    "points": {"grid": {"rectangle": [0, 0, 4, 4], "spacing": 1.0}, "production": 0.1},
    "robots": [{
        "name": "ring",
        "path": {"circle": {"center": [2, 2], "radius": 1.0}},
        "footprint": {"radius": 0.5},
        "consumption": 1.0,
        "speed": {"min": 0.1, "max": 1.0},
        "basis": {"kind": "rectangular", "count": 8},
    }],
}


def _rows(check: Any) -> dict[str, Any]:
    return {i.name: i for i in check.items}


def test_uncovered_points_match_the_annulus() -> None:
    sc = scenario_from_dict(RING)
    res = check_design(sc)
    xy = np.asarray(sc.points.xy)
    d = np.hypot(xy[:, 0] - 2, xy[:, 1] - 2)
    want = np.flatnonzero((d < 0.5) | (d > 1.5))
    assert want.size == 17
    np.testing.assert_array_equal(res.uncovered, want)
    rows = _rows(res)
    assert not rows["coverage"].ok
    assert "17 points" in rows["coverage"].detail
    assert rows["stabilisable alone"].ok
    assert not res.ok


def test_a_point_no_robot_can_stabilise() -> None:
    """Point (2, 1) gets p = 50 > c: even covered all the time it gains 49/s."""
    doc = copy.deepcopy(RING)
    doc["points"] = {"xy": [[2.0, 1.0], [3.0, 2.0]], "production": [50.0, 0.1]}
    res = check_design(scenario_from_dict(doc))
    rows = _rows(res)
    assert rows["coverage"].ok
    assert not rows["stabilisable alone"].ok
    np.testing.assert_array_equal(res.unstabilisable, [0])


def _two_circles(start_a: float) -> Any:
    """Unit circles around (0, 0) and (1.2, 0): they cross at (0.6, +-0.8)."""
    robot = {"footprint": {"radius": 0.5}, "consumption": 1.0,
             "speed": {"min": 0.1, "max": 0.5}, "basis": {"kind": "rectangular", "count": 4}}
    return scenario_from_dict({
        "points": {"xy": [[0.0, 0.0], [1.2, 0.0]], "production": 0.01},
        "robots": [
            {**robot, "name": "a", "path": {"circle": {"center": [0, 0], "radius": 1.0}},
             "start": start_a},
            {**robot, "name": "b", "path": {"circle": {"center": [1.2, 0], "radius": 1.0}}},
        ],
    })


def _arc_length_nearest(path: Any, xy: tuple[float, float]) -> float:
    s = np.linspace(0.0, path.length, 20001)[:-1]
    d = np.linalg.norm(np.asarray(path.point_at(s)) - np.asarray(xy), axis=1)
    return float(s[int(np.argmin(d))])


def test_start_inside_a_zone_and_zone_share() -> None:
    probe = _two_circles(0.0)
    at_cross = _arc_length_nearest(probe.robots[0].path, (0.6, 0.8))
    far = _arc_length_nearest(probe.robots[0].path, (-1.0, 0.0))  # 1.2 m from b's circle
    inside = _rows(check_design(_two_circles(at_cross)))
    outside = _rows(check_design(_two_circles(far)))
    assert not inside["starts"].ok
    assert "a (start" in inside["starts"].detail
    assert outside["starts"].ok
    zones = outside["collision zones"]
    assert zones.ok
    assert "zones" in zones.detail
    assert "waiting" in zones.detail
    from persimon.avoidance import find_zones
    from persimon.planning import zone_share

    sc = _two_circles(far)
    share = zone_share(sc, find_zones(sc))
    # Both crossings lie in zones: each covers at least the arc within clearance 0.5 m of
    # the other circle around a crossing, and the zones cannot cover the far side (angle pi
    # of a lies 1.2 m from b), so 0 < share < 1.
    assert all(0.05 < v < 0.95 for v in share.values()), share


def test_cli_exit_codes_and_plot(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(RING))
    fig = tmp_path / "bad.png"
    res = CliRunner().invoke(app, ["check", str(bad), "--plot", str(fig)])
    assert res.exit_code == 3, res.output
    assert "FAIL" in res.output
    assert "17 points" in res.output
    assert fig.exists()
    good = copy.deepcopy(RING)
    good["points"] = {"xy": [[3.0, 2.0], [2.0, 3.0]], "production": 0.1}
    ok = tmp_path / "ok.yaml"
    ok.write_text(yaml.safe_dump(good))
    res = CliRunner().invoke(app, ["check", str(ok)])
    assert res.exit_code == 0, res.output
    assert "FAIL" not in res.output


def test_map_draws_a_red_cross_on_every_uncovered_point() -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from persimon.plotting import plot_scenario

    sc = scenario_from_dict(RING)
    res = check_design(sc)
    art = plot_scenario(sc, uncovered=res.uncovered, point_size=4.0)
    canvas = FigureCanvasAgg(art.ax.figure)
    canvas.draw()
    (cross,) = art.marks
    np.testing.assert_array_equal(cross.get_xydata(), np.asarray(sc.points.xy)[res.uncovered])
    img = np.asarray(canvas.buffer_rgba())[..., :3].astype(int)
    h = img.shape[0]
    red = (img[..., 0] > 180) & (img[..., 1] < 90) & (img[..., 2] < 90)
    for x, y in np.asarray(sc.points.xy)[res.uncovered]:
        px, py = art.ax.transData.transform((x, y))
        r0, c0 = round(h - py), round(px)
        assert red[r0 - 4 : r0 + 5, c0 - 4 : c0 + 5].any(), (x, y)
    covered = np.setdiff1d(np.arange(len(sc.points.xy)), res.uncovered)
    for x, y in np.asarray(sc.points.xy)[covered]:
        px, py = art.ax.transData.transform((x, y))
        r0, c0 = round(h - py), round(px)
        assert not red[r0 - 2 : r0 + 3, c0 - 2 : c0 + 3].any(), (x, y)


def test_plot_map_cli_marks_uncovered_points(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(RING))
    fig = tmp_path / "map.svg"
    res = CliRunner().invoke(app, ["plot", str(bad), "--kind", "map", "-o", str(fig)])
    assert res.exit_code == 0, res.output
    assert "uncovered (17)" in fig.read_text()  # the legend entry of the 17 red crosses


def test_short_cells_are_a_warning_with_or_without_acceleration_limits() -> None:
    # 40 cells of 0.457 m on an 18.3 m loop; braking 0.8 -> 0.1 m/s at 0.5 m/s² needs
    # (0.64 - 0.01) / (2 * 0.5) = 0.63 m: short, but solve plans ramps across cells.
    from persimon.planning import check_design
    from persimon.scenario import scenario_from_dict

    for limits in ({}, {"max_accel": 0.5, "max_decel": 0.5}):
        doc = {
            "points": {"xy": [[3.0, 3.0]], "production": 0.01},
            "robots": [{"name": "w", "path": {"rounded_rectangle": {
                "center": [3, 3], "width": 5, "height": 5, "corner_radius": 1.0}},
                "footprint": {"radius": 2.6}, "consumption": 1.0,
                "speed": {"min": 0.1, "max": 0.8, **limits},
                "basis": {"kind": "rectangular", "count": 40}}],
            "avoidance": {"braking_deceleration": 0.5},
        }
        item = next(i for i in check_design(scenario_from_dict(doc)).items
                    if i.name == "braking")
        assert item.ok
        assert item.warn
        assert "0.63 m" in item.detail
