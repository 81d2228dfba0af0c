"""Reading the data a scenario refers to: point CSV files, grids, bumps, path files."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon.errors import ScenarioError

__all__ = ["bump_production", "grid_points", "read_path_file", "read_points_csv"]

FloatArray = NDArray[np.float64]


def _read_text(path: Path, where: str) -> str:
    from persimon._io import read_input_bytes
    from persimon.errors import InputError

    if path.is_dir():
        msg = f"{where}: expected a file, got a directory: {path}"
        raise ScenarioError(msg)
    if not path.exists():
        msg = f"{where}: file not found: {path}"
        raise ScenarioError(msg)
    try:
        # Bounded: a link to /dev/zero or a huge file fails at once (docs/limits.md).
        return read_input_bytes(path, where).decode("utf-8-sig")
    except InputError as e:
        raise ScenarioError(str(e)) from None
    except UnicodeDecodeError as e:
        msg = f"{where}: cannot read {path}: not UTF-8 text (byte {e.start}: {e.reason})"
        raise ScenarioError(msg) from None


def _read_csv(
    path: Path, where: str, required: tuple[str, ...], optional: tuple[str, ...] = ()
) -> tuple[dict[str, FloatArray], list[str]]:
    """Numeric columns by (lower-cased) header name; the header row is required."""
    text = _read_text(path, where)
    fast = _numeric_columns(text, required, optional)
    if fast is not None:
        return fast
    rows = [r for r in csv.reader(text.splitlines()) if any(c.strip() for c in r)]
    if not rows:
        msg = f"{where}: {path} is empty (expected a header row {','.join(required)})"
        raise ScenarioError(msg)
    header = [h.strip().lower() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        msg = (
            f"{where}: {path} needs a header row with columns {','.join(required)} "
            f"(got {','.join(rows[0]) or 'an empty row'})"
        )
        raise ScenarioError(msg)
    wanted = [c for c in (*required, *optional) if c in header]
    cols: dict[str, list[float]] = {c: [] for c in wanted}
    for lineno, row in enumerate(rows[1:], start=2):
        for c in wanted:
            j = header.index(c)
            cell = row[j].strip() if j < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
                cell = cell or "an empty cell"
            if not math.isfinite(value):
                msg = (
                    f"{where}: {path} line {lineno}, column {c}: expected a finite number "
                    f"(got {cell})"
                )
                raise ScenarioError(msg)
            cols[c].append(value)
    if not rows[1:]:
        msg = f"{where}: {path} has a header but no data rows"
        raise ScenarioError(msg)
    return {c: np.array(v, dtype=np.float64) for c, v in cols.items()}, wanted


def _numeric_columns(
    text: str, required: tuple[str, ...], optional: tuple[str, ...]
) -> tuple[dict[str, FloatArray], list[str]] | None:
    """The columns parsed in C (``numpy.loadtxt``) when the file is plain numbers.

    ``None`` for anything else (quotes, blank or short rows, a cell that is not a finite
    number, no data): the row-by-row reader then gives the answer or the exact error, so this
    only speeds up files it reads to the same values (float parsing is correctly rounded in
    both). A 2,000,000-row file: about 2 s instead of 9 s.
    """
    if '"' in text:
        return None
    lines = text.splitlines()
    h = next((k for k, ln in enumerate(lines) if ln.strip(" \t,")), None)
    if h is None:
        return None
    header = [c.strip().lower() for c in lines[h].split(",")]
    wanted = [c for c in (*required, *optional) if c in header]
    if any(c not in header for c in required) or h + 1 >= len(lines):
        return None
    try:
        values = np.loadtxt(lines[h + 1:], delimiter=",", comments=None, ndmin=2,
                            usecols=[header.index(c) for c in wanted], dtype=np.float64)
    except ValueError:
        return None
    # Every data line must be a row (loadtxt skips empty lines; so does the reader).
    if values.shape[0] == 0 or not np.all(np.isfinite(values)):
        return None
    return {c: np.ascontiguousarray(values[:, k]) for k, c in enumerate(wanted)}, wanted


def read_points_csv(path: Path, where: str) -> tuple[FloatArray, FloatArray | None]:
    """``(xy (N, 2), production (N,) or None)`` from a CSV with columns x, y[, production]."""
    cols, _ = _read_csv(path, where, ("x", "y"), ("production",))
    xy = np.column_stack([cols["x"], cols["y"]])
    return xy, cols.get("production")


def grid_points(
    *,
    rectangle: tuple[float, float, float, float] | None,
    polygon: list[tuple[float, float]] | None,
    spacing: float,
    where: str,
) -> FloatArray:
    """Square grid of ``spacing`` anchored at the lower-left corner of the region's bounds.

    Points on the boundary are included (a rectangle's corners are grid points when its sides
    are multiples of ``spacing``); polygon membership is shapely's ``covers``.
    """
    if rectangle is not None:
        xmin, ymin, xmax, ymax = rectangle
    else:
        assert polygon is not None
        arr = np.asarray(polygon, dtype=np.float64)
        xmin, ymin = arr.min(axis=0)
        xmax, ymax = arr.max(axis=0)
    # A relative slack keeps the far boundary when its distance is a multiple of the spacing
    # up to rounding.
    nx = 1 + math.floor((xmax - xmin) / spacing + 1e-9)
    ny = 1 + math.floor((ymax - ymin) / spacing + 1e-9)
    if nx * ny > 2_000_000:
        msg = (
            f"{where}.spacing: the grid would have {nx * ny} points (more than 2000000); "
            f"use a larger spacing (got {spacing:g} m)"
        )
        raise ScenarioError(msg)
    gx, gy = np.meshgrid(
        xmin + spacing * np.arange(nx), ymin + spacing * np.arange(ny), indexing="xy"
    )
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    if polygon is not None:
        import shapely

        poly = shapely.Polygon(polygon)
        if not poly.is_valid or poly.area <= 0:
            msg = (
                f"{where}.polygon: must be a simple polygon with positive area "
                f"(got {shapely.is_valid_reason(poly)})"
            )
            raise ScenarioError(msg)
        inside = shapely.covers(poly, shapely.points(xy))
        xy = xy[inside]
    if xy.shape[0] == 0:
        msg = (
            f"{where}: no grid point lies in the region; use a smaller spacing (got {spacing:g} m)"
        )
        raise ScenarioError(msg)
    return xy


def bump_production(
    xy: FloatArray, base: float, bumps: list[tuple[tuple[float, float], float, float]]
) -> FloatArray:
    """``base + Σ_k amplitude_k exp(-|q - center_k|² / (2 sigma_k²))`` at each point."""
    out = np.full(xy.shape[0], float(base))
    for center, sigma, amplitude in bumps:
        d2 = np.sum((xy - np.asarray(center, dtype=np.float64)) ** 2, axis=1)
        out += amplitude * np.exp(-d2 / (2.0 * sigma**2))
    return out


def _linestring_coords(doc: Any, where: str, path: Path) -> list[Any]:
    kind = doc.get("type") if isinstance(doc, dict) else None
    if kind == "FeatureCollection":
        feats = doc.get("features")
        if not isinstance(feats, list) or len(feats) != 1:
            n = len(feats) if isinstance(feats, list) else 0
            msg = (
                f"{where}: {path} must hold exactly one LineString feature (got a "
                f"FeatureCollection with {n} features)"
            )
            raise ScenarioError(msg)
        return _linestring_coords(feats[0], where, path)
    if kind == "Feature":
        return _linestring_coords(doc.get("geometry"), where, path)
    if kind == "LineString":
        coords = doc.get("coordinates")
        if isinstance(coords, list):
            return coords
    got = kind if isinstance(kind, str) else type(doc).__name__
    msg = f"{where}: {path} must be a GeoJSON LineString, Feature or FeatureCollection (got {got})"
    raise ScenarioError(msg)


def read_path_file(path: Path, where: str) -> FloatArray:
    """Waypoints ``(M, 2)`` from a CSV (header x,y) or a GeoJSON LineString file.

    A closing waypoint equal to the first one is dropped (the path is closed anyway).
    """
    suffix = path.suffix.lower()
    if suffix == ".csv":
        cols, _ = _read_csv(path, where, ("x", "y"))
        wp = np.column_stack([cols["x"], cols["y"]])
    elif suffix in (".geojson", ".json"):
        text = _read_text(path, where)
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            msg = (
                f"{where}: malformed GeoJSON in {path} at line {e.lineno}, column {e.colno}: "
                f"{e.msg}"
            )
            raise ScenarioError(msg) from None
        coords = _linestring_coords(doc, where, path)
        try:
            wp = np.array([[float(c[0]), float(c[1])] for c in coords], dtype=np.float64)
        except (TypeError, ValueError, IndexError):
            msg = f"{where}: {path} LineString coordinates must be [x, y] number pairs"
            raise ScenarioError(msg) from None
        if wp.size and not np.all(np.isfinite(wp)):
            msg = f"{where}: {path} LineString coordinates must be finite numbers"
            raise ScenarioError(msg)
    else:
        msg = f"{where}: unsupported path file suffix {path.suffix!r} (expected .csv or .geojson)"
        raise ScenarioError(msg)
    if wp.shape[0] > 1 and np.array_equal(wp[0], wp[-1]):
        wp = wp[:-1]
    return wp.reshape(-1, 2)
