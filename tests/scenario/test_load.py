"""Loading scenario files: the minimal form in every format, and every bad input."""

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


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".toml", ".json"])
def test_minimal_form_is_the_same_model_in_every_format(
    doc: dict[str, Any], write: Write, same: Callable[..., None], suffix: str
) -> None:
    reference = scenario_from_dict(doc)
    loaded = load_scenario(write(doc, "scenario" + suffix))
    same(loaded, reference)
    r = loaded.robots[0]
    # Square 6 x 2 m: L = 2 (6 + 2) = 16 m.
    assert r.path.length == pytest.approx(16.0)
    assert r.consumption.tolist() == [2.0, 2.0, 2.0]
    assert loaded.points.production.tolist() == [0.1, 0.1, 0.1]
    assert r.speed.v_min.tolist() == [0.1]
    assert r.speed.v_max.tolist() == [1.0]
    assert loaded.source is not None
    assert loaded.source.endswith(suffix)


def test_defaults(doc: dict[str, Any]) -> None:
    del doc["robots"][0]["basis"], doc["robots"][0]["start"]
    sc = scenario_from_dict(doc)
    r = sc.robots[0]
    assert (r.basis.kind, r.basis.count) == ("rectangular", 40)
    assert r.start == 0.0
    assert r.body_radius == 0.2
    assert r.footprint_radius == 1.5
    a = sc.avoidance
    assert (a.safety_distance, a.braking_deceleration, a.reaction_latency) == (0.1, 1.0, 0.1)


def test_default_sub_models_are_valid() -> None:
    # The schema builds its default sub-models without validation (_schema._default): each
    # must be what validating the same values gives, field for field and in what was set.
    from pydantic import BaseModel

    from persimon.scenario import _schema

    found = 0
    for model in vars(_schema).values():
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            continue
        for name, field in model.model_fields.items():
            if field.default_factory is None:
                continue
            value = field.default_factory()  # type: ignore[call-arg]
            if not isinstance(value, BaseModel):
                continue
            found += 1
            checked = type(value).model_validate(value.model_dump(exclude_unset=True))
            assert value == checked, (model.__name__, name)
            assert value.model_fields_set == checked.model_fields_set, (model.__name__, name)
    assert found == 4  # robots[].basis, robots[].model, avoidance, field

def test_model_is_frozen_and_arrays_read_only(doc: dict[str, Any]) -> None:
    sc = scenario_from_dict(doc)
    with pytest.raises(ValueError, match="read-only"):
        sc.points.xy[0, 0] = 5.0
    with pytest.raises(ValueError, match="read-only"):
        sc.robots[0].consumption[0] = 5.0
    with pytest.raises(AttributeError):
        sc.robots = ()  # type: ignore[misc]


def test_robot_lookup(doc: dict[str, Any]) -> None:
    r2 = json.loads(json.dumps(doc["robots"][0]))
    r2["name"] = "r2"
    doc["robots"].append(r2)
    sc = scenario_from_dict(doc)
    assert sc.robot("r2") is sc.robots[1]
    with pytest.raises(ScenarioError, match=r"no robot named 'r9' \(the scenario has r1, r2\)"):
        sc.robot("r9")


def test_yaml_scientific_notation_is_a_number(tmp_path: Path, doc: dict[str, Any]) -> None:
    # YAML 1.1 would read "1e-1" as a string; scenario files treat it as the number 0.1.
    text = (
        "points:\n  xy: [[0, 0], [2, 0]]\n  production: 1e-1\n"
        "robots:\n  - name: r1\n    path: {waypoints: [[-1, -1], [3, -1], [3, 1], [-1, 1]]}\n"
        "    footprint: {radius: 1.5}\n    consumption: 2\n    speed: {min: 1e-1, max: 1}\n"
    )
    p = tmp_path / "s.yaml"
    p.write_text(text)
    sc = load_scenario(p)
    assert sc.points.production.tolist() == [0.1, 0.1]
    assert sc.robots[0].speed.v_min.tolist() == [0.1]


def test_numpy_inputs_accepted(doc: dict[str, Any]) -> None:
    doc["points"]["xy"] = np.array(doc["points"]["xy"])
    doc["robots"][0]["consumption"] = np.array([1.0, 2.0, 3.0])
    sc = scenario_from_dict(doc)
    assert sc.robots[0].consumption.tolist() == [1.0, 2.0, 3.0]


# --------------------------------------------------------------------------- bad input


def _error(doc: dict[str, Any]) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(doc)
    text = str(info.value)
    assert "\n" not in text
    return text


def _set(doc: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """Set ``doc[a][b][0][c] = value`` for ``path = "a.b.0.c"``."""
    *head, last = path.split(".")
    node: Any = doc
    for key in head:
        node = node[int(key)] if key.isdigit() else node[key]
    node[int(last) if last.isdigit() else last] = value
    return doc


def _with_two_robots(doc: dict[str, Any]) -> dict[str, Any]:
    r2 = json.loads(json.dumps(doc["robots"][0]))
    r2["name"] = "r2"
    doc["robots"].append(r2)
    return doc


BAD_VALUES = [
    # (field to set, value, expected message)
    ("robots.0.speed.min", -0.5, "robots[0].speed.min: must be >= 0 m/s (got -0.5)"),
    ("robots.0.speed.max", 0.0, "robots[0].speed.max: must be > 0 m/s (got 0.0)"),
    ("robots.0.speed.max", -1, "robots[0].speed.max: must be > 0 m/s (got -1)"),
    ("robots.0.footprint.radius", 0, "robots[0].footprint.radius: must be > 0 m (got 0)"),
    ("robots.0.footprint.radius", -2.0, "robots[0].footprint.radius: must be > 0 m (got -2.0)"),
    ("points.production", -0.1, "points.production: must be >= 0 field units/s (got -0.1)"),
    ("points.production", math.nan, "points.production: must be a finite number"),
    (
        "points.production",
        [0.1, -1.0, 0.1],
        "points.production[1]: must be >= 0 field units/s (got -1.0)",
    ),
    (
        "points.production",
        [0.1, math.nan, 0.1],
        "points.production[1]: must be a finite number (got nan)",
    ),
    ("robots.0.consumption", -2.0, "robots[0].consumption: must be >= 0 field units/s (got -2.0)"),
    ("robots.0.consumption", math.nan, "robots[0].consumption: must be a finite number"),
    (
        "robots.0.consumption",
        {"base": 1},
        "robots[0].consumption: must be a number or a list of numbers, one per point "
        "(got a mapping with keys {base})",
    ),
    ("points.production", "high", "points.production: must be a number (got 'high')"),
    (
        "points.production",
        {"bumps": [{"center": [0, 0], "sigma": 0, "amplitude": 1}]},
        "points.production.bumps[0].sigma: must be > 0 m (got 0)",
    ),
    (
        "robots.0.consumption",
        [1.0, 2.0],
        "robots[0].consumption: expected one value per point, 3 (got a list of 2)",
    ),
    (
        "robots.0.consumption",
        [1.0, 2.0, 3.0, 4.0],
        "robots[0].consumption: expected one value per point, 3 (got a list of 4)",
    ),
    ("points.production", [0.1, 0.1], "points.production: expected one value per point, 3 (got 2)"),
    ("robots.0.speed.min", "fast", "robots[0].speed.min: must be a number (got 'fast')"),
    ("robots.0.speed.min", True, "robots[0].speed.min: must be a number (got true)"),
    (
        "robots.0.speed.min",
        2.0,
        "robots[0].speed.min: must be <= robots[0].speed.max = 1 m/s (got 2)",
    ),
    ("robots.0.start", -1.0, "robots[0].start: must be >= 0 m (got -1.0)"),
    ("robots.0.start", 16.0, "robots[0].start: must be in [0, 16) m, the path length (got 16)"),
    ("robots.0.body_radius", 0.0, "robots[0].body_radius: must be > 0 m (got 0.0)"),
    ("robots.0.name", "", "robots[0].name: must be a non-empty string"),
    (
        "robots.0.path.waypoints",
        [[0, 0], [1, 0], [0, 0]],
        "robots[0].path.waypoints: a closed path needs at least 3 distinct waypoints (got 2)",
    ),
    (
        "robots.0.path.waypoints",
        [[0, 0], [1, 0]],
        "robots[0].path.waypoints: a closed path needs at least 3 distinct waypoints (got 2)",
    ),
    (
        "robots.0.path.waypoints",
        [[0, 0, 1], [1, 0], [1, 1]],
        "robots[0].path.waypoints[0]: must be a pair [x, y] (got [0, 0, 1])",
    ),
    (
        "robots.0.basis",
        {"kind": "triangular", "count": 3},
        "robots[0].basis.kind: must be one of 'rectangular', 'aligned' or 'bspline' "
        "(got 'triangular')",
    ),
    (
        "robots.0.basis",
        {"kind": "rectangular"},
        "robots[0].basis: basis kind 'rectangular' needs 'count'",
    ),
    (
        "robots.0.basis",
        {"kind": "aligned", "count": 4},
        "robots[0].basis: 'count' does not apply to basis kind 'aligned'",
    ),
    (
        "robots.0.basis",
        {"kind": "bspline", "count": 3},
        "robots[0].basis: a periodic B-spline basis of degree 3 needs count > 3 (got 3)",
    ),
    (
        "robots.0.basis",
        {"kind": "rectangular", "count": 2.5},
        "robots[0].basis.count: must be an integer (got 2.5)",
    ),
    (
        "robots.0.basis",
        {"kind": "rectangular", "count": 0},
        "robots[0].basis.count: must be >= 1 (got 0)",
    ),
    (
        "robots.0.path",
        {},
        "robots[0].path: give exactly one of 'waypoints', 'circle', 'ellipse', "
        "'rounded_rectangle', 'spline', 'file' (got none)",
    ),
    (
        "robots.0.path",
        {"circle": {"center": [0, 0], "radius": 1}, "waypoints": [[0, 0]]},
        "robots[0].path: give exactly one of 'waypoints', 'circle', 'ellipse', "
        "'rounded_rectangle', 'spline', 'file' (got 'waypoints' and 'circle')",
    ),
    (
        "robots.0.path",
        {"circle": {"center": [0, 0], "radius": -1}},
        "robots[0].path.circle.radius: must be > 0 m (got -1)",
    ),
    (
        "robots.0.path",
        {"waypoints": [[0, 0], [1, 0], [1, 1]], "tolerance": 0},
        "robots[0].path.tolerance: must be >= 1e-06 m (got 0)",
    ),
    (
        "robots.0.path",
        {"circle": {"center": [0, 0], "radius": 1e9}, "tolerance": 1e-6},
        "robots[0].path.tolerance: too small for a curve of this size (about 7.02e+07 polyline "
        "vertices, more than 200000); give a larger tolerance (got 1e-06 m)",
    ),
    (
        "robots.0.path",
        {"circle": {"center": [0, 0], "radius": 1e300}},
        "robots[0].path.tolerance: too small for a curve of this size (about 7.02e+151",
    ),
    ("robots", [], "robots: must have at least 1 items (got 0)"),
    ("points.xy", [], "points.xy: must list at least one point (got an empty list)"),
    ("points.xy", [[0, math.inf], [1, 1], [2, 2]], "points.xy[0][1]: must be a finite number"),
    (
        "avoidance",
        {"safety_distance": -0.1},
        "avoidance.safety_distance: must be >= 0 m (got -0.1)",
    ),
    (
        "avoidance",
        {"braking_deceleration": 0},
        "avoidance.braking_deceleration: must be > 0 m/s² (got 0)",
    ),
    (
        "robots.0.speed",
        {"min": 0.1, "max": 1.0, "lateral_acceleration": 1.0},
        "robots[0].speed.lateral_acceleration: needs a smooth path",
    ),
    (
        "robots.0.speed",
        {"min": 0.1, "max": 1.0, "overrides": [{"from": 1, "to": 2}]},
        "robots[0].speed.overrides[0]: an override needs 'min', 'max', 'max_accel' or "
        "'max_decel' (got none)",
    ),
    (
        "robots.0.speed",
        {"min": 0.1, "max": 1.0, "overrides": [{"from": 1, "to": 20, "max": 2}]},
        "robots[0].speed.overrides[0].to: must be within the path length [0, 16] m (got 20)",
    ),
    (
        "robots.0.speed",
        {"min": 0.1, "max": 1.0, "overrides": [{"from": 1, "to": 2, "max": 0.05}]},
        "robots[0].speed.overrides[0]: the minimum speed 0.1 m/s exceeds the maximum 0.05 m/s "
        "on [1, 2) m",
    ),
    (
        "robots.0.speed",
        {"min": 0.1, "max": 1.0, "overrides": [{"from": 3, "to": 3, "max": 2}]},
        "robots[0].speed.overrides[0]: 'from' and 'to' must differ (got both 3 m)",
    ),
    ("robots.0.speed", {"min": 0.1}, "robots[0].speed.max: required key is missing"),
    ("points", {"production": 0.1}, "points: give exactly one of 'xy', 'csv' or 'grid' (got none)"),
    ("points", {"xy": [[0, 0]]}, "points: 'production' is required with 'xy' or 'grid'"),
    (
        "points",
        [[0, 0]],
        "points: must be a mapping with keys xy, csv, grid, production (got [[0, 0]])",
    ),
]


@pytest.mark.parametrize(("field", "value", "message"), BAD_VALUES)
def test_bad_value_names_the_field(
    doc: dict[str, Any], field: str, value: Any, message: str
) -> None:
    assert message in _error(_set(doc, field, value))


@pytest.mark.parametrize(
    ("field", "key", "message"),
    [
        ("robots.0", "footprnt", "robots[0].footprnt: unknown key (did you mean 'footprint'?)"),
        ("robots.0.speed", "mx", "robots[0].speed.mx: unknown key (did you mean 'max'?)"),
        ("points", "productoin", "points.productoin: unknown key (did you mean 'production'?)"),
        ("", "robot", "robot: unknown key (did you mean 'robots'?)"),
        ("robots.0", "zzz", "robots[0].zzz: unknown key (expected one of name, path, footprint,"),
    ],
)
def test_unknown_key_suggests_the_closest(
    doc: dict[str, Any], field: str, key: str, message: str
) -> None:
    node: Any = doc
    for k in filter(None, field.split(".")):
        node = node[int(k)] if k.isdigit() else node[k]
    node[key] = 1
    assert message in _error(doc)


def test_unknown_key_in_second_robot(doc: dict[str, Any]) -> None:
    _with_two_robots(doc)
    doc["robots"][1]["speed"]["minimum"] = 0.1
    assert "robots[1].speed.minimum: unknown key (did you mean 'min'?)" in _error(doc)


def test_second_robot_error_has_its_index(doc: dict[str, Any]) -> None:
    _with_two_robots(doc)
    doc["robots"][1]["speed"]["min"] = -0.5
    assert _error(doc) == "robots[1].speed.min: must be >= 0 m/s (got -0.5)"


def test_duplicate_robot_names(doc: dict[str, Any]) -> None:
    _with_two_robots(doc)
    doc["robots"][1]["name"] = "r1"
    assert "robots[1].name: duplicate robot name 'r1' (also robots[0].name)" in _error(doc)


def test_not_a_mapping() -> None:
    with pytest.raises(
        ScenarioError, match=r"scenario: must be a mapping with keys points, robots"
    ):
        scenario_from_dict([1, 2])  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r"\(got an empty document\)"):
        scenario_from_dict(None)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- files


def test_missing_file(tmp_path: Path) -> None:
    p = tmp_path / "nope.yaml"
    with pytest.raises(ScenarioError, match=r"^scenario file not found: .*nope\.yaml$"):
        load_scenario(p)


def test_unsupported_suffix(tmp_path: Path) -> None:
    p = tmp_path / "s.txt"
    p.write_text("points: {}")
    with pytest.raises(
        ScenarioError,
        match=r"unsupported scenario file suffix '\.txt' "
        r"\(expected \.yaml, \.yml, \.toml or \.json\)",
    ):
        load_scenario(p)


def test_malformed_yaml_names_the_line(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text("points:\n  xy: [[0, 0]]\n  production: [0.1\nrobots: []\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    text = str(info.value)
    assert "malformed YAML at line 4" in text
    assert "\n" not in text


def test_yaml_tab_indentation(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text("points:\n\txy: [[0, 0]]\n")
    with pytest.raises(ScenarioError, match=r"malformed YAML at line 2"):
        load_scenario(p)


def test_yaml_duplicate_key(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text("points: {xy: [[0, 0]], production: 0.1}\npoints: {}\nrobots: []\n")
    with pytest.raises(ScenarioError, match=r"malformed YAML at line 2.*duplicate key 'points'"):
        load_scenario(p)


def test_malformed_toml(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text("[points]\nxy = = 3\n")
    with pytest.raises(ScenarioError, match=r"s\.toml: malformed TOML: .*line 2"):
        load_scenario(p)


def test_malformed_json(tmp_path: Path) -> None:
    p = tmp_path / "s.json"
    p.write_text('{"points": {"xy": [[0, 0]],}\n}')
    with pytest.raises(ScenarioError, match=r"s\.json: malformed JSON at line 1, column 28"):
        load_scenario(p)


def test_file_errors_are_prefixed_with_the_file(write: Write, doc: dict[str, Any]) -> None:
    doc["robots"][0]["speed"]["min"] = -0.5
    p = write(doc, "s.yaml")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert str(info.value) == f"{p}: robots[0].speed.min: must be >= 0 m/s (got -0.5)"


def test_yaml_nan_rejected(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text(
        "points: {xy: [[0, 0], [1, 0]], production: [.nan, 0.1]}\nrobots:\n"
        "  - {name: r1, path: {waypoints: [[-1, -1], [2, -1], [2, 1]]}, footprint: {radius: 1},"
        " consumption: 1, speed: {min: 0.1, max: 1}}\n"
    )
    with pytest.raises(ScenarioError, match=r"points\.production\[0\]: must be a finite number"):
        load_scenario(p)


def test_json_nan_rejected(tmp_path: Path, doc: dict[str, Any]) -> None:
    doc["robots"][0]["consumption"] = [1.0, float("nan"), 1.0]
    p = tmp_path / "s.json"
    p.write_text(json.dumps(doc))  # json.dumps writes the non-standard token NaN
    assert "NaN" in p.read_text()
    with pytest.raises(ScenarioError, match=r"robots\[0\]\.consumption\[1\]: must be a finite"):
        load_scenario(p)


def test_json_duplicate_key(tmp_path: Path) -> None:
    p = tmp_path / "s.json"
    p.write_text('{"points": {}, "points": {}}')
    with pytest.raises(ScenarioError, match=r"malformed JSON: found duplicate key 'points'"):
        load_scenario(p)


def test_empty_yaml(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text("# nothing here\n")
    with pytest.raises(
        ScenarioError, match=r"s\.yaml: scenario: must be a mapping .*empty document"
    ):
        load_scenario(p)
