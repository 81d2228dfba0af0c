"""Reading scenario files (YAML, TOML, JSON) into the frozen :class:`Scenario` model."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from pydantic import ValidationError

from persimon._arrays import distinct_rows
from persimon._io import read_input_bytes
from persimon.errors import InputError, ScenarioError
from persimon.scenario._messages import show, validation_message
from persimon.scenario._model import (
    AvoidanceSettings,
    BasisSpec,
    FieldModel,
    Points,
    Robot,
    Scenario,
)
from persimon.scenario._schema import (
    PathSchema,
    PointsSchema,
    ProductionFieldSchema,
    RobotSchema,
    ScenarioSchema,
)
from persimon.scenario._sources import (
    bump_production,
    grid_points,
    read_path_file,
    read_points_csv,
)
from persimon.scenario._speed import build_speed_limits
from persimon.scenario._yaml import AliasError, load_yaml

__all__ = ["SUFFIXES", "load_scenario", "parse_scenario_text", "scenario_from_dict"]

#: Scenario file suffixes and their formats.
SUFFIXES = {".yaml": "yaml", ".yml": "yaml", ".toml": "toml", ".json": "json"}

def _read_bounded_text(p: Path, what: str) -> str:
    """UTF-8 text (BOM allowed) of an input file, within the input size limit.

    Folders, devices and pipes are refused before they are opened, and the read stops at
    :func:`persimon._io.max_input_bytes` (``/dev/zero`` or a huge file fails at once).
    """
    if p.is_dir():
        msg = f"{what} expected, got a directory: {p}"
        raise ScenarioError(msg)
    if not p.exists():
        msg = f"{what} not found: {p}"
        raise ScenarioError(msg)
    try:
        data = read_input_bytes(p, what)
        return data.decode("utf-8-sig")
    except InputError as e:
        raise ScenarioError(str(e)) from None
    except UnicodeDecodeError as e:
        msg = f"cannot read {what} {p}: not UTF-8 text (byte {e.start}: {e.reason})"
        raise ScenarioError(msg) from None


FloatArray = NDArray[np.float64]


def _json_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            msg = f"found duplicate key {k!r}"
            raise ValueError(msg)
        out[k] = v
    return out


def parse_scenario_text(text: str, fmt: str, source: str) -> Any:
    """Parse ``text`` as ``fmt`` ("yaml", "toml" or "json"); syntax errors name the line."""
    if fmt == "yaml":
        try:
            return load_yaml(text)
        except AliasError as e:
            msg = f"{source}: refused YAML: {e}"
            raise ScenarioError(msg) from None
        except RecursionError:
            msg = f"{source}: refused YAML: nested too deeply"
            raise ScenarioError(msg) from None
        except yaml.MarkedYAMLError as e:
            mark = e.problem_mark or e.context_mark
            where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
            what = e.problem or e.context or "syntax error"
            msg = f"{source}: malformed YAML{where}: {what}"
            raise ScenarioError(msg) from None
        except yaml.YAMLError as e:
            msg = f"{source}: malformed YAML: {' '.join(str(e).split())}"
            raise ScenarioError(msg) from None
    if fmt == "toml":
        import tomllib  # only TOML scenarios need it

        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            msg = f"{source}: malformed TOML: {e}"
            raise ScenarioError(msg) from None
    if fmt == "json":
        try:
            return json.loads(text, object_pairs_hook=_json_object)
        except json.JSONDecodeError as e:
            msg = f"{source}: malformed JSON at line {e.lineno}, column {e.colno}: {e.msg}"
            raise ScenarioError(msg) from None
        except ValueError as e:
            msg = f"{source}: malformed JSON: {e}"
            raise ScenarioError(msg) from None
    msg = f"unknown scenario format {fmt!r} (expected yaml, toml or json)"
    raise ScenarioError(msg)


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read, validate and build a scenario from a YAML, TOML or JSON file.

    Relative file names inside the scenario (``points.csv``, ``path.file``) are taken relative
    to the scenario file's folder.

    Raises
    ------
    ScenarioError
        With one line naming the field path, what was expected and what came
        (CLI exit status 2). See ``docs/scenario.md``.
    """
    p = Path(path)
    fmt = SUFFIXES.get(p.suffix.lower())
    if fmt is None:
        msg = (
            f"{p}: unsupported scenario file suffix {p.suffix or '(none)'!r} "
            "(expected .yaml, .yml, .toml or .json)"
        )
        raise ScenarioError(msg)
    text = _read_bounded_text(p, "scenario file")
    data = parse_scenario_text(text, fmt, str(p))
    # Parsed text holds only built-in types: nothing for _plain to convert (it would only
    # copy every list, ~5 ms at 10,000 points).
    return _scenario(data, p.parent, str(p))


#: Exact types that :func:`_plain` passes through unchanged (subclasses take the slow path).
_SCALARS = frozenset({int, float, str, bool, type(None)})


def _plain(obj: Any) -> Any:
    # Accept numpy arrays and scalars from library callers; pydantic's list types do not.
    # Lists of plain scalars (a point list has 10,000 of them) are copied at C speed:
    # set(map(type, ...)) looks at each element once without a Python call per element.
    if type(obj) is list:
        kinds = set(map(type, obj))
        if kinds <= _SCALARS:
            return list(obj)
        if kinds == {list}:
            return [list(v) if set(map(type, v)) <= _SCALARS else _plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return obj


def scenario_from_dict(
    data: Any, *, base_dir: str | os.PathLike[str] | None = None, source: str | None = None
) -> Scenario:
    """Validate a parsed scenario document and build the frozen :class:`Scenario`.

    Parameters
    ----------
    data : mapping
        The document, as parsed from YAML/TOML/JSON (see ``docs/scenario.md``).
    base_dir : path, optional
        Folder that relative file names are resolved against (default: the working folder).
    source : str, optional
        Name of the file the data came from; prefixes error messages and is kept on the model.

    Examples
    --------
    >>> sc = scenario_from_dict({
    ...     "points": {"xy": [[0, 0], [1, 0]], "production": 0.1},
    ...     "robots": [{"name": "r1", "path": {"waypoints": [[-1, -1], [2, -1], [2, 1], [-1, 1]]},
    ...                 "footprint": {"radius": 1.5}, "consumption": 2.0,
    ...                 "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "aligned"}}]})
    >>> sc.robots[0].path.length, sc.robots[0].consumption.tolist()
    (10.0, [2.0, 2.0])
    """
    return _scenario(_plain(data), Path(base_dir) if base_dir is not None else Path.cwd(),
                     source)


def _scenario(data: Any, base: Path, source: str | None) -> Scenario:
    """:func:`scenario_from_dict` of a document of built-in types only."""
    prefix = f"{source}: " if source else ""
    if not isinstance(data, dict):
        what = "an empty document" if data is None else show(data)
        msg = f"{prefix}scenario: must be a mapping with keys points, robots (got {what})"
        raise ScenarioError(msg)
    try:
        schema = ScenarioSchema.model_validate(data)
    except ValidationError as e:
        raise ScenarioError(prefix + validation_message(e, ScenarioSchema)) from None
    try:
        return _build(schema, base, source)
    except ScenarioError as e:
        raise ScenarioError(prefix + str(e)) from None


def _build(schema: ScenarioSchema, base: Path, source: str | None) -> Scenario:
    points = _build_points(schema.points, base)
    n = len(points)
    seen: dict[str, int] = {}
    robots = []
    for i, rs in enumerate(schema.robots):
        if rs.name in seen:
            msg = (
                f"robots[{i}].name: duplicate robot name {rs.name!r} (also robots[{seen[rs.name]}]"
                ".name); give every robot a unique name"
            )
            raise ScenarioError(msg)
        seen[rs.name] = i
        robots.append(_build_robot(rs, i, n, base))
    a = schema.avoidance
    avoidance = AvoidanceSettings(
        safety_distance=a.safety_distance,
        braking_deceleration=a.braking_deceleration,
        reaction_latency=a.reaction_latency,
        min_gap=a.min_gap,
    )
    f = schema.field
    if f.model == "linear" and (f.process_noise is not None or f.measurement_noise is not None):
        msg = (
            "field.process_noise and field.measurement_noise apply to field.model: kalman "
            "only (got model: linear)"
        )
        raise ScenarioError(msg)

    def per_point(v: float | list[float] | ProductionFieldSchema | None,
                  name: str) -> FloatArray | None:
        if v is None:
            return None
        if isinstance(v, ProductionFieldSchema):  # base + Gaussian bumps, as for production
            a = bump_production(points.xy, v.base, [(b.center, b.sigma, b.amplitude)
                                                    for b in v.bumps])
            if np.any(a < 0):
                i = int(np.argmin(a))
                msg = f"field.{name}.bumps: negative at points[{i}] (got {a[i]:.4g}); must be >= 0"
                raise ScenarioError(msg)
            return a
        a = np.asarray(v, dtype=np.float64)
        if a.ndim == 0:
            return np.full(n, float(a))
        if a.shape != (n,):
            msg = f"field.{name}: expected a number or one value per point, {n} (got {a.size})"
            raise ScenarioError(msg)
        return a

    field_model = FieldModel(
        f.model, per_point(f.process_noise, "process_noise"),
        per_point(f.measurement_noise, "measurement_noise"),
    )
    return Scenario(points=points, robots=tuple(robots), avoidance=avoidance, source=source,
                    field_model=field_model)


def _resolve_file(base: Path, name: str) -> Path:
    p = Path(name).expanduser()
    return p if p.is_absolute() else base / p


def _build_points(ps: PointsSchema, base: Path) -> Points:
    csv_production = None
    if ps.xy is not None:
        xy = np.array(ps.xy, dtype=np.float64).reshape(-1, 2)
        if xy.shape[0] == 0:
            msg = "points.xy: must list at least one point (got an empty list)"
            raise ScenarioError(msg)
    elif ps.csv is not None:
        xy, csv_production = read_points_csv(_resolve_file(base, ps.csv), "points.csv")
        if csv_production is not None and ps.production is not None:
            msg = (
                "points.production: the CSV file already has a production column; give one or "
                "the other (got both)"
            )
            raise ScenarioError(msg)
        if csv_production is None and ps.production is None:
            msg = (
                "points.production: required when the CSV file has no production column "
                "(got neither)"
            )
            raise ScenarioError(msg)
    else:
        g = ps.grid
        assert g is not None
        xy = grid_points(
            rectangle=g.rectangle, polygon=g.polygon, spacing=g.spacing, where="points.grid"
        )
    n = xy.shape[0]
    _check_coordinates(xy, "points")
    prod = ps.production
    if csv_production is not None:
        production = csv_production
    elif isinstance(prod, ProductionFieldSchema):
        bumps = [(b.center, b.sigma, b.amplitude) for b in prod.bumps]
        production = bump_production(xy, prod.base, bumps)
        if np.any(production < 0):
            i = int(np.argmin(production))
            msg = (
                f"points.production.bumps: the bumps give a negative production at "
                f"points[{i}] ({xy[i, 0]:g}, {xy[i, 1]:g}) (got {production[i]:.4g}); production "
                "must be >= 0 everywhere — raise base or reduce the negative amplitudes"
            )
            raise ScenarioError(msg)
    elif isinstance(prod, list):
        if len(prod) != n:
            msg = f"points.production: expected one value per point, {n} (got {len(prod)})"
            raise ScenarioError(msg)
        production = np.array(prod, dtype=np.float64)
    else:
        assert prod is not None
        production = np.full(n, float(prod))
    return Points(xy, production)


def _check_coordinates(xy: np.ndarray, where: str) -> None:
    from persimon.geometry._path import MAX_COORDINATE

    bad = np.flatnonzero(~np.all(np.abs(xy) <= MAX_COORDINATE, axis=1))
    if bad.size:
        i = int(bad[0])
        msg = (
            f"{where}[{i}]: coordinates must be finite and within ±{MAX_COORDINATE:g} m "
            f"(got ({xy[i, 0]:g}, {xy[i, 1]:g})); give coordinates in metres"
        )
        raise ScenarioError(msg)


def _build_path(ps: PathSchema, where: str, base: Path) -> Any:
    from persimon.geometry import ClosedPath

    tol = ps.tolerance
    _check_vertex_budget(ps, where)
    try:
        if ps.waypoints is not None or ps.file is not None:
            if ps.file is not None:
                wp = read_path_file(_resolve_file(base, ps.file), f"{where}.file")
                key = f"{where}.file"
            else:
                wp = np.array(ps.waypoints, dtype=np.float64).reshape(-1, 2)
                key = f"{where}.waypoints"
            distinct = distinct_rows(wp) if wp.size else 0
            if distinct < 3:
                msg = f"{key}: a closed path needs at least 3 distinct waypoints (got {distinct})"
                raise ScenarioError(msg)
            return ClosedPath.polyline(wp)
        if ps.circle is not None:
            c = ps.circle
            return ClosedPath.circle(c.center, c.radius, tolerance=tol)
        if ps.ellipse is not None:
            e = ps.ellipse
            return ClosedPath.ellipse(e.center, e.a, e.b, e.angle, tolerance=tol)
        if ps.rounded_rectangle is not None:
            r = ps.rounded_rectangle
            return ClosedPath.rounded_rectangle(
                r.center, r.width, r.height, r.corner_radius, r.angle, tolerance=tol
            )
        assert ps.spline is not None
        cp = np.array(ps.spline.control_points, dtype=np.float64)
        distinct = distinct_rows(cp)
        if distinct < 3:
            msg = (
                f"{where}.spline.control_points: a closed spline needs at least 3 distinct "
                f"control points (got {distinct})"
            )
            raise ScenarioError(msg)
        # Nearly degenerate control points give 0/0 curvature samples; the geometry reports
        # them as a ScenarioError, so numpy's warnings would only add noise on stderr.
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            return ClosedPath.spline(cp, tolerance=tol)
    except ScenarioError as e:
        if str(e).startswith(where):
            raise
        msg = f"{where}: {e}"
        raise ScenarioError(msg) from None
    except InputError as e:
        msg = f"{where}: {e}"
        raise ScenarioError(msg) from None
    except (ValueError, ArithmeticError) as e:
        # Degenerate numbers (say, a huge radius) that the geometry could not sample.
        msg = f"{where}: cannot build this path ({type(e).__name__}: {e}); check its numbers"
        raise ScenarioError(msg) from None


#: Most polyline vertices a smooth path may be sampled into.
MAX_VERTICES = 200_000


def _check_vertex_budget(ps: PathSchema, where: str) -> None:
    """Refuse a tolerance so small (or a curve so large) that sampling would not end."""
    if ps.circle is not None:
        size = ps.circle.radius
    elif ps.ellipse is not None:
        size = max(ps.ellipse.a, ps.ellipse.b) ** 2 / min(ps.ellipse.a, ps.ellipse.b)
    elif ps.rounded_rectangle is not None:
        size = ps.rounded_rectangle.corner_radius
    elif ps.spline is not None:
        cp = np.array(ps.spline.control_points, dtype=np.float64)
        size = float(np.ptp(cp, axis=0).max())
    else:
        return
    # A circle of radius R sampled with sagitta <= tol needs about π sqrt(R / (2 tol)) chords;
    # the ellipse's largest radius of curvature is a²/b. Splines are judged by their extent.
    estimate = math.pi * math.sqrt(size / (2.0 * ps.tolerance))
    # Beyond eight decades between the curve's size and the tolerance, double precision
    # arc-length tables stop resolving the refinement (seen as non-terminating sampling).
    if not math.isfinite(estimate) or estimate > MAX_VERTICES or size > 1e8 * ps.tolerance:
        msg = (
            f"{where}.tolerance: too small for a curve of this size (about {estimate:.3g} "
            f"polyline vertices, more than {MAX_VERTICES}); give a larger tolerance "
            f"(got {ps.tolerance:g} m)"
        )
        raise ScenarioError(msg)


def _build_robot(rs: RobotSchema, i: int, n: int, base: Path) -> Robot:
    from persimon.geometry._path import MAX_COORDINATE

    where = f"robots[{i}]"
    if not rs.footprint.radius <= MAX_COORDINATE:
        msg = (
            f"{where}.footprint.radius: must be at most {MAX_COORDINATE:g} m "
            f"(got {rs.footprint.radius:g})"
        )
        raise ScenarioError(msg)
    path = _build_path(rs.path, f"{where}.path", base)
    length = float(path.length)
    if isinstance(rs.consumption, list):
        if len(rs.consumption) != n:
            msg = (
                f"{where}.consumption: expected one value per point, {n} "
                f"(got a list of {len(rs.consumption)})"
            )
            raise ScenarioError(msg)
        consumption = np.array(rs.consumption, dtype=np.float64)
    else:
        consumption = np.full(n, float(rs.consumption))
    sp = rs.speed
    curvature = getattr(path, "curvature", None)
    model = _robot_model(rs.model)
    # The platform's own bound (a quadrotor's g·tan(tilt)) where the file gives no limit:
    # the planner then plans motions the platform can fly (issue 11 §5).
    bound = getattr(model, "acceleration_bound", None)
    speed = build_speed_limits(
        where=f"{where}.speed",
        length=length,
        v_min=sp.min,
        v_max=sp.max,
        overrides=[(o.from_, o.to, o.min, o.max, o.max_accel, o.max_decel) for o in sp.overrides],
        lateral_acceleration=sp.lateral_acceleration,
        vertex_s=None if curvature is None else np.asarray(path.cumulative),
        vertex_curvature=None if curvature is None else np.asarray(curvature),
        max_accel=bound if sp.max_accel is None else sp.max_accel,
        max_decel=bound if sp.max_decel is None else sp.max_decel,
    )
    if rs.start >= length:
        msg = f"{where}.start: must be in [0, {length:g}) m, the path length (got {rs.start:g})"
        raise ScenarioError(msg)
    b = rs.basis
    basis = BasisSpec(
        kind=b.kind,
        count=b.count,
        degree=3 if b.degree is None else b.degree,
        merge_tolerance=1e-6 if b.merge_tolerance is None else b.merge_tolerance,
    )
    return Robot(
        name=rs.name,
        path=path,
        footprint_radius=rs.footprint.radius,
        consumption=consumption,
        speed=speed,
        basis=basis,
        start=rs.start,
        body_radius=rs.body_radius,
        laps_per_period=rs.laps_per_period,
        model=model,
    )


def _robot_model(ms: Any) -> Any:
    """The robot model value of a validated ``robots[].model`` (looked up by kind)."""
    from persimon.scenario._robot_models import ROBOT_MODELS

    fields = ms.model_dump()
    return ROBOT_MODELS[fields.pop("kind")](**fields)
