"""The scenario file schema: pydantic models at the file edge (``extra="forbid"`` everywhere).

These models only check the *shape* and per-field ranges of a file. Everything that needs
more than one field (minimum against maximum speed, consumption lists against the number of
points, stretches against the path length) is checked while the frozen model is built, in
``_build.py``, so that each message can name its own field path.

Unions are tagged with callable discriminators whose tags start with ``<``; the error
translation (``_messages.py``) drops such tags from locations so that a user sees
``points.production[3]`` rather than pydantic's internal union member names.
"""

# No `from __future__ import annotations` here: pydantic would evaluate every field's
# annotation string when each model is created (75 evaluations, ~3 ms of a start); the
# methods that return their own model name it in quotes.
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Strict,
    Tag,
    model_validator,
)

__all__ = [
    "AvoidanceSchema",
    "BasisSchema",
    "BumpSchema",
    "CircleSchema",
    "EllipseSchema",
    "FootprintSchema",
    "GridSchema",
    "OverrideSchema",
    "PathSchema",
    "PointsSchema",
    "ProductionFieldSchema",
    "RobotSchema",
    "RoundedRectangleSchema",
    "ScenarioSchema",
    "SpeedSchema",
    "SplineSchema",
]


def _unit(unit: str) -> dict[str, Any]:
    # The unit travels with the field so that error messages can say "must be > 0 m/s".
    return {"unit": unit}


#: A real number: ints and floats, never booleans or strings; NaN/inf rejected by the config.
Real = Annotated[float, Strict()]
Metres = Annotated[float, Strict(), Field(json_schema_extra=_unit("m"))]
PositiveMetres = Annotated[float, Strict(), Field(gt=0, json_schema_extra=_unit("m"))]
NonNegMetres = Annotated[float, Strict(), Field(ge=0, json_schema_extra=_unit("m"))]
Speed = Annotated[float, Strict(), Field(gt=0, json_schema_extra=_unit("m/s"))]
# A zero minimum speed is a valid limit (minmax accepts it); the margin objective refuses it
# at solve time with the reason (the period would grow without bound).
MinSpeed = Annotated[float, Strict(), Field(ge=0, json_schema_extra=_unit("m/s"))]
#: A tangential acceleration or braking limit along the path.
Accel = Annotated[float, Strict(), Field(gt=0, json_schema_extra=_unit("m/s²"))]
Rate = Annotated[float, Strict(), Field(ge=0, json_schema_extra=_unit("field units/s"))]
XY = tuple[Real, Real]


def _no_items() -> list[Any]:
    """An empty list (a Python function: pydantic inspects a ``default_factory``'s signature,
    and ``inspect.signature(list)`` parses its text signature with ``tokenize``, whose
    first use compiles its regexes: 6 ms of every start)."""
    return []


def _default(model: Any, **values: Any) -> Any:
    """A default sub-model, built without validation (``model_construct``).

    The values are valid by construction (the tests validate each default); a default
    *instance* in the class body would build that model's validator at import, before
    ``defer_build`` could defer it (four validators and pydantic's plugin scan, ~5 ms of
    every start), and a validating factory would build it at first use.
    """
    return model.model_construct(**values)


class _Model(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        frozen=True,
        allow_inf_nan=False,
        populate_by_name=False,
        # Validators are built when a model first validates, not at import: validating a
        # scenario builds the root's schema (and the nested models' within it) once,
        # instead of every model building its own validator up front (~2.5 ms of a start).
        defer_build=True,
    )


def _kind(value: Any) -> str:
    """Discriminate scalar / list / mapping inputs of a union (tags start with '<')."""
    if isinstance(value, dict):
        return "<mapping>"
    if isinstance(value, list | tuple):
        return "<list>"
    return "<scalar>"


# --------------------------------------------------------------------------- points


class BumpSchema(_Model):
    """One Gaussian bump ``amplitude * exp(-|q - center|^2 / (2 sigma^2))``."""

    center: XY
    sigma: PositiveMetres
    amplitude: Annotated[float, Strict(), Field(json_schema_extra=_unit("field units/s"))]


class ProductionFieldSchema(_Model):
    """Production as a function of position: ``base`` plus a sum of Gaussian bumps."""

    base: Rate = 0.0
    bumps: list[BumpSchema] = Field(default_factory=_no_items)


ProductionSpec = Annotated[
    Annotated[Rate, Tag("<scalar>")]
    | Annotated[list[Rate], Tag("<list>")]
    | Annotated[ProductionFieldSchema, Tag("<mapping>")],
    Discriminator(_kind),
]


class GridSchema(_Model):
    """A square grid of spacing ``spacing`` clipped to a rectangle or a polygon."""

    rectangle: tuple[Real, Real, Real, Real] | None = None
    polygon: Annotated[list[XY], Field(min_length=3)] | None = None
    spacing: PositiveMetres

    @model_validator(mode="after")
    def _one_region(self) -> "GridSchema":
        given = [k for k in ("rectangle", "polygon") if getattr(self, k) is not None]
        if len(given) != 1:
            got = "neither" if not given else "both"
            msg = f"give exactly one of 'rectangle' or 'polygon' (got {got})"
            raise ValueError(msg)
        if self.rectangle is not None:
            xmin, ymin, xmax, ymax = self.rectangle
            if not (xmin <= xmax and ymin <= ymax):
                msg = (
                    "rectangle must be [xmin, ymin, xmax, ymax] with xmin <= xmax and "
                    f"ymin <= ymax (got {list(self.rectangle)})"
                )
                raise ValueError(msg)
        return self


class PointsSchema(_Model):
    """Points of interest: explicit ``xy``, a ``csv`` file, or a ``grid``; plus production."""

    xy: list[XY] | None = None
    csv: str | None = None
    grid: GridSchema | None = None
    production: ProductionSpec | None = None

    @model_validator(mode="after")
    def _one_source(self) -> "PointsSchema":
        given = [k for k in ("xy", "csv", "grid") if getattr(self, k) is not None]
        if len(given) != 1:
            got = "none" if not given else " and ".join(repr(g) for g in given)
            msg = f"give exactly one of 'xy', 'csv' or 'grid' (got {got})"
            raise ValueError(msg)
        if self.production is None and self.csv is None:
            msg = (
                "'production' is required with 'xy' or 'grid' (a scalar, one value per point, "
                "or {base, bumps})"
            )
            raise ValueError(msg)
        return self


# --------------------------------------------------------------------------- paths


class CircleSchema(_Model):
    center: XY
    radius: PositiveMetres


class EllipseSchema(_Model):
    center: XY
    a: PositiveMetres
    b: PositiveMetres
    angle: Annotated[float, Strict(), Field(json_schema_extra=_unit("rad"))] = 0.0


class RoundedRectangleSchema(_Model):
    center: XY
    width: PositiveMetres
    height: PositiveMetres
    corner_radius: PositiveMetres
    angle: Annotated[float, Strict(), Field(json_schema_extra=_unit("rad"))] = 0.0

    @model_validator(mode="after")
    def _corner_fits(self) -> "RoundedRectangleSchema":
        half = min(self.width, self.height) / 2
        if self.corner_radius > half:
            msg = (
                f"corner_radius must be <= min(width, height) / 2 = {half:g} m "
                f"(got {self.corner_radius:g})"
            )
            raise ValueError(msg)
        return self


class SplineSchema(_Model):
    control_points: Annotated[list[XY], Field(min_length=3)]


PATH_KINDS = ("waypoints", "circle", "ellipse", "rounded_rectangle", "spline", "file")


class PathSchema(_Model):
    """A closed path: exactly one of the kinds in ``PATH_KINDS``, plus a ``tolerance``."""

    waypoints: list[XY] | None = None
    circle: CircleSchema | None = None
    ellipse: EllipseSchema | None = None
    rounded_rectangle: RoundedRectangleSchema | None = None
    spline: SplineSchema | None = None
    file: str | None = None
    # Below a micrometre the polyline only grows (vertices ~ tolerance^-1/2), never better.
    tolerance: Annotated[float, Strict(), Field(ge=1e-6, json_schema_extra=_unit("m"))] = 1e-3

    @model_validator(mode="after")
    def _one_kind(self) -> "PathSchema":
        given = [k for k in PATH_KINDS if getattr(self, k) is not None]
        if len(given) != 1:
            got = "none" if not given else " and ".join(repr(g) for g in given)
            kinds = ", ".join(repr(k) for k in PATH_KINDS)
            msg = f"give exactly one of {kinds} (got {got})"
            raise ValueError(msg)
        return self

    @property
    def kind(self) -> str:
        """The path kind that was given."""
        return next(k for k in PATH_KINDS if getattr(self, k) is not None)


# --------------------------------------------------------------------------- robots


class FootprintSchema(_Model):
    radius: PositiveMetres


class OverrideSchema(_Model):
    """Speed limits on the stretch ``[from, to)`` of arc length (wraps if ``from > to``)."""

    from_: Annotated[NonNegMetres, Field(alias="from")]
    to: NonNegMetres
    min: MinSpeed | None = None
    max: Speed | None = None
    max_accel: Accel | None = None
    max_decel: Accel | None = None

    @model_validator(mode="after")
    def _something(self) -> "OverrideSchema":
        if all(x is None for x in (self.min, self.max, self.max_accel, self.max_decel)):
            msg = "an override needs 'min', 'max', 'max_accel' or 'max_decel' (got none)"
            raise ValueError(msg)
        if self.from_ == self.to:
            msg = f"'from' and 'to' must differ (got both {self.to:g} m)"
            raise ValueError(msg)
        return self


class SpeedSchema(_Model):
    min: MinSpeed
    max: Speed
    overrides: list[OverrideSchema] = Field(default_factory=_no_items)
    lateral_acceleration: (
        Annotated[float, Strict(), Field(gt=0, json_schema_extra=_unit("m/s²"))] | None
    ) = None
    max_accel: Accel | None = None
    max_decel: Accel | None = None


class BasisSchema(_Model):
    kind: Literal["rectangular", "aligned", "bspline"]
    count: Annotated[int, Strict(), Field(ge=1)] | None = None
    degree: Annotated[int, Strict(), Field(ge=0, le=5)] | None = None
    merge_tolerance: (
        Annotated[float, Strict(), Field(gt=0, json_schema_extra=_unit("m"))] | None
    ) = None

    @model_validator(mode="after")
    def _keys_fit_kind(self) -> "BasisSchema":
        allowed = {
            "rectangular": {"count"},
            "aligned": {"merge_tolerance"},
            "bspline": {"count", "degree"},
        }[self.kind]
        for key in ("count", "degree", "merge_tolerance"):
            if getattr(self, key) is not None and key not in allowed:
                msg = f"'{key}' does not apply to basis kind '{self.kind}'"
                raise ValueError(msg)
        if self.kind in ("rectangular", "bspline") and self.count is None:
            msg = f"basis kind '{self.kind}' needs 'count' (the number of basis functions)"
            raise ValueError(msg)
        if self.kind == "bspline":
            degree = 3 if self.degree is None else self.degree
            if self.count is not None and self.count <= degree:
                msg = (
                    f"a periodic B-spline basis of degree {degree} needs count > {degree} "
                    f"(got {self.count})"
                )
                raise ValueError(msg)
        return self


ConsumptionSpec = Annotated[
    Annotated[Rate, Tag("<scalar>")] | Annotated[list[Rate], Tag("<list>")],
    Discriminator(_kind),
]


class UnicycleModelSchema(_Model):
    kind: Literal["unicycle"]


class QuadrotorModelSchema(_Model):
    kind: Literal["quadrotor"]
    altitude: NonNegMetres
    max_tilt_deg: Annotated[float, Strict(), Field(gt=0, le=60)] = 20.0
    max_thrust_ratio: Annotated[float, Strict(), Field(gt=1)] = 2.0
    downwash: PositiveMetres = 0.5


RobotModelSchema = Annotated[UnicycleModelSchema | QuadrotorModelSchema,
                             Field(discriminator="kind")]


class RobotSchema(_Model):
    name: Annotated[str, Strict(), Field(min_length=1)]
    path: PathSchema
    footprint: FootprintSchema
    consumption: ConsumptionSpec
    speed: SpeedSchema
    basis: BasisSchema = Field(default_factory=lambda: _default(BasisSchema, kind="rectangular",
                                                               count=40))
    start: NonNegMetres = 0.0
    body_radius: PositiveMetres = 0.2
    laps_per_period: Annotated[int, Strict(), Field(ge=1)] | None = None
    model: RobotModelSchema = Field(default_factory=lambda: _default(UnicycleModelSchema,
                                                                     kind="unicycle"))


class AvoidanceSchema(_Model):
    safety_distance: NonNegMetres = 0.1
    braking_deceleration: Annotated[
        float, Strict(), Field(gt=0, json_schema_extra=_unit("m/s²"))
    ] = 1.0
    reaction_latency: Annotated[float, Strict(), Field(ge=0, json_schema_extra=_unit("s"))] = 0.1
    min_gap: Annotated[float, Strict(), Field(ge=0, json_schema_extra=_unit("s"))] | None = None


NoiseRate = Annotated[float, Strict(), Field(ge=0, json_schema_extra=_unit("variance/s"))]
NoiseIntensity = Annotated[float, Strict(), Field(gt=0, json_schema_extra=_unit("variance·s"))]


class FieldSchema(_Model):
    """Which field the points carry: the linear (dust) field or the Kalman variance field."""

    model: Literal["linear", "kalman"] = "linear"
    process_noise: NoiseRate | list[NoiseRate] | ProductionFieldSchema | None = None
    measurement_noise: NoiseIntensity | list[NoiseIntensity] | None = None


class ScenarioSchema(_Model):
    points: PointsSchema
    robots: Annotated[list[RobotSchema], Field(min_length=1)]
    avoidance: AvoidanceSchema = Field(default_factory=lambda: _default(AvoidanceSchema))
    field: FieldSchema = Field(default_factory=lambda: _default(FieldSchema))
