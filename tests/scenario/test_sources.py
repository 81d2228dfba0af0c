"""Scenario extensions: points from CSV / grids / bumps, every path kind, path files."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from persimon.errors import ScenarioError
from persimon.scenario import load_scenario, scenario_from_dict

Write = Callable[[dict[str, Any], str], Path]


# --------------------------------------------------------------------------- points


def test_points_from_csv_relative_to_the_scenario_file(
    tmp_path: Path, doc: dict[str, Any], write: Write
) -> None:
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "pts.csv").write_text("x, y ,Production,id\n0,0,0.1,a\n2,0,0.3,b\n")
    doc["points"] = {"csv": "data/pts.csv"}
    sc = load_scenario(write(doc, "s.yaml"))
    assert sc.points.xy.tolist() == [[0.0, 0.0], [2.0, 0.0]]
    assert sc.points.production.tolist() == [0.1, 0.3]
    assert sc.robots[0].consumption.tolist() == [2.0, 2.0]


def test_points_csv_without_production_column_takes_the_key(
    tmp_path: Path, doc: dict[str, Any]
) -> None:
    (tmp_path / "pts.csv").write_text("x,y\n0,0\n1,0\n")
    doc["points"] = {"csv": "pts.csv", "production": [0.1, 0.2]}
    sc = scenario_from_dict(doc, base_dir=tmp_path)
    assert sc.points.production.tolist() == [0.1, 0.2]


@pytest.mark.parametrize(
    ("text", "production", "message"),
    [
        ("x,y\n0,0\n", None, "points.production: required when the CSV file has no production"),
        ("x,y,production\n0,0,1\n", 0.1, "the CSV file already has a production column"),
        (
            "a,b\n0,0\n",
            None,
            "points.csv: .*pts.csv needs a header row with columns x,y "
            r"\(got a,b\)",
        ),
        (
            "x,y,production\n0,0,0.1\n1,zz,0.1\n",
            None,
            r"points.csv: .*pts.csv line 3, column y: expected a finite number \(got zz\)",
        ),
        ("x,y,production\n0,0,nan\n", None, "line 2, column production: expected a finite number"),
        (
            "x,y,production\n0,0,-0.5\n",
            None,
            r"points.production\[0\]: must be a finite rate >= 0"
            r" field units/s at points\[0\] \(0, 0\) \(got -0.5\)",
        ),
        ("x,y,production\n", None, "has a header but no data rows"),
        ("", None, "is empty"),
    ],
)
def test_points_csv_errors(
    tmp_path: Path, doc: dict[str, Any], text: str, production: Any, message: str
) -> None:
    (tmp_path / "pts.csv").write_text(text)
    doc["points"] = {"csv": "pts.csv"}
    if production is not None:
        doc["points"]["production"] = production
    doc["robots"][0]["consumption"] = 2.0
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(doc, base_dir=tmp_path)


def test_points_csv_missing(tmp_path: Path, doc: dict[str, Any]) -> None:
    doc["points"] = {"csv": "nope.csv"}
    with pytest.raises(ScenarioError, match=r"^points.csv: file not found: .*nope.csv$"):
        scenario_from_dict(doc, base_dir=tmp_path)


def test_grid_over_rectangle(doc: dict[str, Any]) -> None:
    # x in {0, 0.5, ..., 4}: 9 columns; y in {-1, -0.5, ..., 1}: 5 rows -> 45 points.
    doc["points"] = {"grid": {"rectangle": [0, -1, 4, 1], "spacing": 0.5}, "production": 0.2}
    sc = scenario_from_dict(doc)
    assert len(sc.points) == 45
    assert sc.points.xy.min(axis=0).tolist() == [0.0, -1.0]
    assert sc.points.xy.max(axis=0).tolist() == [4.0, 1.0]
    assert np.all(sc.points.production == 0.2)


def test_grid_over_polygon(doc: dict[str, Any]) -> None:
    # Right triangle (0,0), (4,0), (0,4), spacing 1: grid points with i + j <= 4 (boundary
    # included), i.e. 5 + 4 + 3 + 2 + 1 = 15 points.
    doc["points"] = {
        "grid": {"polygon": [[0, 0], [4, 0], [0, 4]], "spacing": 1.0},
        "production": 0.1,
    }
    sc = scenario_from_dict(doc)
    assert len(sc.points) == 15
    assert np.all(sc.points.xy.sum(axis=1) <= 4.0)


def test_bump_production(doc: dict[str, Any]) -> None:
    # At the centre: base + amplitude = 0.05 + 0.4; one sigma away: 0.05 + 0.4 e^{-1/2};
    # the second bump at distance 10 with sigma 1 adds 0.3 e^{-50} (about 6e-23).
    doc["points"] = {
        "xy": [[1.0, 1.0], [3.0, 1.0], [11.0, 1.0]],
        "production": {
            "base": 0.05,
            "bumps": [
                {"center": [1.0, 1.0], "sigma": 2.0, "amplitude": 0.4},
                {"center": [11.0, 1.0], "sigma": 1.0, "amplitude": 0.3},
            ],
        },
    }
    p = scenario_from_dict(doc).points.production
    assert p[0] == pytest.approx(0.45 + 0.3 * math.exp(-50))
    assert p[1] == pytest.approx(0.05 + 0.4 * math.exp(-0.5) + 0.3 * math.exp(-32))
    assert p[2] == pytest.approx(0.05 + 0.3 + 0.4 * math.exp(-12.5))


def test_negative_bumps_are_an_error(doc: dict[str, Any]) -> None:
    doc["points"]["production"] = {
        "base": 0.1,
        "bumps": [{"center": [2.0, 0.0], "sigma": 1.0, "amplitude": -0.5}],
    }
    with pytest.raises(
        ScenarioError,
        match=r"points.production.bumps: the bumps give a negative "
        r"production at points\[1\] \(2, 0\) \(got -0.4\)",
    ):
        scenario_from_dict(doc)


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        (
            {"spacing": 1.0},
            "points.grid: give exactly one of 'rectangle' or 'polygon' "
            r"\(got neither\)",
        ),
        (
            {"rectangle": [0, 0, 1, 1], "polygon": [[0, 0], [1, 0], [0, 1]], "spacing": 1.0},
            r"\(got both\)",
        ),
        ({"rectangle": [2, 0, 1, 1], "spacing": 1.0}, "xmin <= xmax"),
        (
            {"rectangle": [0, 0, 1], "spacing": 1.0},
            r"points.grid.rectangle: must be \[xmin, ymin, xmax, ymax\]",
        ),
        ({"rectangle": [0, 0, 1, 1], "spacing": 0}, "points.grid.spacing: must be > 0 m"),
        (
            {"polygon": [[0, 0], [1, 1], [1, 0], [0, 1]], "spacing": 0.1},
            "points.grid.polygon: must be a simple polygon",
        ),
        (
            {"polygon": [[0.2, 0.1], [0.3, 0.2], [0.1, 0.2]], "spacing": 1.0},
            "points.grid: no grid point lies in the region",
        ),
        ({"rectangle": [0, 0, 1e4, 1e4], "spacing": 1e-2}, "points.grid.spacing: the grid would"),
    ],
)
def test_grid_errors(doc: dict[str, Any], grid: dict[str, Any], message: str) -> None:
    doc["points"] = {"grid": grid, "production": 0.1}
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(doc)


# --------------------------------------------------------------------------- paths


def _path(doc: dict[str, Any], path: dict[str, Any], base_dir: Path | None = None) -> Any:
    doc["robots"][0]["path"] = path
    return scenario_from_dict(doc, base_dir=base_dir).robots[0].path


def test_circle(doc: dict[str, Any]) -> None:
    p = _path(doc, {"circle": {"center": [1.0, 2.0], "radius": 3.0}, "tolerance": 1e-4})
    # The inscribed polygon is at most the tolerance away from the circle: L ≈ 2π·3.
    assert p.length == pytest.approx(2 * math.pi * 3.0, rel=1e-4)
    r = np.hypot(p.vertices[:, 0] - 1.0, p.vertices[:, 1] - 2.0)
    np.testing.assert_allclose(r, 3.0)
    assert p.source_error <= 1e-4
    np.testing.assert_allclose(p.curvature, 1 / 3.0, rtol=1e-9)


def test_ellipse(doc: dict[str, Any]) -> None:
    p = _path(doc, {"ellipse": {"center": [0, 0], "a": 3.0, "b": 1.0, "angle": math.pi / 2}})
    # Ramanujan's perimeter approximation (error ~1e-5 relative at this eccentricity).
    a, b = 3.0, 1.0
    h = ((a - b) / (a + b)) ** 2
    ramanujan = math.pi * (a + b) * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h)))
    assert p.length == pytest.approx(ramanujan, rel=1e-3)
    # Rotated by 90°: the long axis is along y.
    assert np.ptp(p.vertices[:, 1]) == pytest.approx(6.0, rel=1e-3)
    assert np.ptp(p.vertices[:, 0]) == pytest.approx(2.0, rel=1e-3)


def test_rounded_rectangle(doc: dict[str, Any]) -> None:
    p = _path(
        doc,
        {
            "rounded_rectangle": {"center": [0, 0], "width": 6, "height": 4, "corner_radius": 1},
            "tolerance": 1e-6,
        },
    )
    # Straight parts 2 (6 - 2) + 2 (4 - 2) = 12, four quarter circles = 2π.
    assert p.length == pytest.approx(12 + 2 * math.pi, rel=1e-5)


def test_rounded_rectangle_corner_too_large(doc: dict[str, Any]) -> None:
    with pytest.raises(
        ScenarioError,
        match=r"robots\[0\].path.rounded_rectangle: corner_radius "
        r"must be <= min\(width, height\) / 2 = 2 m \(got 3\)",
    ):
        _path(
            doc,
            {"rounded_rectangle": {"center": [0, 0], "width": 6, "height": 4, "corner_radius": 3}},
        )


def test_spline_passes_near_its_control_points(doc: dict[str, Any]) -> None:
    cps = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]
    p = _path(doc, {"spline": {"control_points": cps}})
    assert p.curvature is not None
    assert p.length > 0
    d = np.min(
        np.hypot(*(p.vertices[None, :, :] - np.array(cps)[:, None, :]).transpose(2, 0, 1)), axis=1
    )
    assert np.all(d < 0.01)


def test_spline_needs_three_distinct_points(doc: dict[str, Any]) -> None:
    with pytest.raises(
        ScenarioError,
        match=r"robots\[0\].path.spline.control_points: a closed "
        r"spline needs at least 3 distinct control points \(got 2\)",
    ):
        _path(doc, {"spline": {"control_points": [[0, 0], [1, 0], [0, 0]]}})


def test_huge_spline_for_its_tolerance_is_refused(doc: dict[str, Any]) -> None:
    # Extent 1e6 m at tolerance 1e-3 m: nine decades, beyond what the sampler resolves.
    with pytest.raises(ScenarioError, match=r"robots\[0\].path.tolerance: too small for a curve"):
        _path(doc, {"spline": {"control_points": [[0, 0], [1e6, 0], [0, 1e6]]}})


def test_nearly_degenerate_spline_is_a_clean_error(doc: dict[str, Any]) -> None:
    with pytest.raises(ScenarioError, match=r"^robots\[0\].path: "):
        _path(doc, {"spline": {"control_points": [[0, 0], [1, 0], [0, 1e-9], [1, 1e-9]]}})


def test_path_from_csv(tmp_path: Path, doc: dict[str, Any]) -> None:
    (tmp_path / "loop.csv").write_text("x,y\n-1,-1\n5,-1\n5,1\n-1,1\n-1,-1\n")
    p = _path(doc, {"file": "loop.csv"}, tmp_path)
    assert p.vertices.shape == (4, 2)  # the closing repeat is dropped
    assert p.length == pytest.approx(16.0)


LOOP = [[-1.0, -1.0], [5.0, -1.0], [5.0, 1.0], [-1.0, 1.0]]


@pytest.mark.parametrize(
    "geojson",
    [
        {"type": "LineString", "coordinates": LOOP},
        {
            "type": "Feature",
            "properties": {},
            "geometry": {"type": "LineString", "coordinates": [*LOOP, LOOP[0]]},
        },
        {
            "type": "FeatureCollection",
            "features": [
                {"type": "Feature", "geometry": {"type": "LineString", "coordinates": LOOP}}
            ],
        },
    ],
)
def test_path_from_geojson(tmp_path: Path, doc: dict[str, Any], geojson: dict[str, Any]) -> None:
    (tmp_path / "loop.geojson").write_text(json.dumps(geojson))
    p = _path(doc, {"file": "loop.geojson"}, tmp_path)
    assert p.length == pytest.approx(16.0)


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        (
            "loop.geojson",
            '{"type": "Point", "coordinates": [0, 0]}',
            "must be a GeoJSON LineString, Feature or FeatureCollection \\(got Point\\)",
        ),
        (
            "loop.geojson",
            '{"type": "FeatureCollection", "features": []}',
            "exactly one LineString feature \\(got a FeatureCollection with 0 features\\)",
        ),
        (
            "loop.geojson",
            '{"type": "LineString", "coordinates": [[0, "a"]]}',
            "coordinates must be \\[x, y\\] number pairs",
        ),
        ("loop.geojson", '{"type": ', "malformed GeoJSON .* at line 1"),
        (
            "loop.csv",
            "x,y\n0,0\n1,0\n0,0\n",
            r"robots\[0\].path.file: a closed path needs at least 3 distinct waypoints \(got 2\)",
        ),
        ("loop.txt", "0 0\n", "robots\\[0\\].path.file: unsupported path file suffix '.txt'"),
    ],
)
def test_path_file_errors(
    tmp_path: Path, doc: dict[str, Any], name: str, text: str, message: str
) -> None:
    (tmp_path / name).write_text(text)
    with pytest.raises(ScenarioError, match=message):
        _path(doc, {"file": name}, tmp_path)


def test_path_file_missing(tmp_path: Path, doc: dict[str, Any]) -> None:
    with pytest.raises(ScenarioError, match=r"^robots\[0\].path.file: file not found: .*x.csv$"):
        _path(doc, {"file": "x.csv"}, tmp_path)


# --------------------------------------------------------------------------- robots


def test_heterogeneous_robots(doc: dict[str, Any]) -> None:
    r2 = json.loads(json.dumps(doc["robots"][0]))
    r2.update(
        name="r2",
        footprint={"radius": 0.5},
        consumption=[1.0, 0.0, 3.0],
        body_radius=0.35,
        start=2.5,
        basis={"kind": "bspline", "count": 12},
    )
    r3 = json.loads(json.dumps(doc["robots"][0]))
    r3.update(name="r3", basis={"kind": "aligned", "merge_tolerance": 1e-4})
    doc["robots"] += [r2, r3]
    sc = scenario_from_dict(doc)
    a, b, c = sc.robots
    assert (a.footprint_radius, b.footprint_radius) == (1.5, 0.5)
    assert b.consumption.tolist() == [1.0, 0.0, 3.0]
    assert (b.body_radius, b.start) == (0.35, 2.5)
    assert (b.basis.kind, b.basis.count, b.basis.degree) == ("bspline", 12, 3)
    assert (c.basis.kind, c.basis.count, c.basis.merge_tolerance) == ("aligned", None, 1e-4)
    assert sc.names == ("r1", "r2", "r3")


@pytest.mark.parametrize(
    "text",
    [
        "x,y,production\n0,0,0.1\n1.5e-3, -2 ,3\n",
        "\n\nY,X\n1,2\n\n3,4\n",  # blank lines, upper-case header, other column order
        "x,y,production,id\n0.1,0.2,0.3,a\n1e300,-1e-300,0.30000000000000004,b\n",
        "x,y\n1,2,3,4\n5,6\n",  # extra cells are ignored by the reader
        'x,y\n"1",2\n',  # quotes: only the reader
        "x,y\n1,\n",  # an empty cell: the reader's error
        "x,y\n1_0,2\n",  # Python's float accepts digit separators, numpy does not
    ],
)
def test_points_csv_fast_path_reads_what_the_reader_reads(tmp_path: Path, text: str) -> None:
    # Oracle: the row-by-row csv reader (the fast path switched off), values or error text.
    from persimon.scenario import _sources

    f = tmp_path / "p.csv"
    f.write_text(text)

    def read() -> Any:
        try:
            xy, p = _sources.read_points_csv(f, "points.csv")
        except ScenarioError as e:
            return str(e)
        return xy.tolist(), None if p is None else p.tolist()

    fast = read()
    real = _sources._numeric_columns
    try:
        _sources._numeric_columns = lambda *a: None  # type: ignore[assignment]
        slow = read()
    finally:
        _sources._numeric_columns = real
    assert fast == slow
