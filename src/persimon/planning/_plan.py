"""``plan_paths``: one closed path per robot from the points, their production and the robots.

Pipeline: split the points among the robots (:func:`balanced_partition`, production-weighted
and balanced by each robot's capacity ``c ρ²``), give each part a closed tour (``lanes``:
boustrophedon lanes ``1.5 ρ`` apart, so neighbouring footprints overlap; ``loop``: a TSP tour
through cells of side ``√2 ρ``, which a footprint at the cell's centre covers whole), smooth
it into a periodic spline when the robot has a lateral-acceleration limit, then check the
built path's exact coverage and repair it (each uncovered point is inserted as a waypoint
where it lengthens its robot's tour least) until every point is covered. The result is a
complete scenario, solved for the stability margin. Optionally, local moves of waypoints
towards the LP's binding points are kept when they raise the margin (never lowering it).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon.errors import InputError, PersimonError
from persimon.planning._check import uncovered_points
from persimon.planning._partition import balanced_partition, capacity
from persimon.planning._tours import lanes_tour, loop_tour

__all__ = ["STYLES", "PlannedPaths", "plan_paths"]

FloatArray = NDArray[np.float64]

#: Tour styles :func:`plan_paths` knows.
STYLES = ("loop", "lanes")

#: Coverage repair rounds before giving up.
_REPAIR_ROUNDS = 8
#: Partitions (seeds) tried when choosing the one with the fewest crossings.
_ATTEMPTS = 3


@dataclass(frozen=True)
class PlannedPaths:
    """Result of :func:`plan_paths`.

    Attributes
    ----------
    document : dict
        The complete scenario (plain data, ready to dump as YAML).
    scenario : Scenario
        The same, built.
    margin : float
        Stability margin of the margin-optimal controllers on the planned paths
        (field units/s), recomputed by ``persimon.controllers.solve``.
    part : ndarray of int, shape (N,)
        The robot each point was assigned to.
    zones : tuple
        Collision zones between the planned paths (crossings that could not be avoided).
    history : list of float
        The margin after each accepted improvement move (first: before any).
    notes : list of str
        What the planner had to do (repairs, fallbacks).
    """

    document: dict[str, Any]
    scenario: Any
    margin: float
    part: NDArray[np.intp]
    zones: tuple[Any, ...]
    history: list[float] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _robot_templates(doc: Mapping[str, Any], n: int) -> list[dict[str, Any]]:
    robots = doc.get("robots")
    if not isinstance(robots, list) or not robots or not all(isinstance(r, dict) for r in robots):
        msg = "robots: give at least one robot (name, footprint, consumption, speed) to plan for"
        raise InputError(msg)
    out = []
    for k in range(n):
        r = copy.deepcopy(robots[k % len(robots)])
        if k >= len(robots):
            r["name"] = f"{r.get('name', 'robot')}-{k + 1}"
        r.pop("path", None)
        r.pop("start", None)
        speed = r.get("speed")
        if isinstance(speed, dict) and speed.get("overrides"):
            msg = (
                f"robots[{k % len(robots)}].speed.overrides: speed overrides refer to arc "
                "lengths of a given path, so they cannot apply to a planned one; remove them "
                "for plan-paths"
            )
            raise InputError(msg)
        out.append(r)
    return out


def _path_spec(robot: Mapping[str, Any], W: FloatArray) -> dict[str, Any]:
    smooth = isinstance(robot.get("speed"), dict) and robot["speed"].get(
        "lateral_acceleration"
    ) is not None
    pts = [[float(x), float(y)] for x, y in W]
    if smooth:
        return {"spline": {"control_points": pts}, "tolerance": 1e-3}
    return {"waypoints": pts}


def _build(doc: Mapping[str, Any], base_dir: Any) -> Any:
    from persimon.scenario import scenario_from_dict

    return scenario_from_dict(dict(doc), base_dir=base_dir)


def _insert(W: FloatArray, q: FloatArray) -> FloatArray:
    """``W`` with ``q`` inserted where it lengthens the closed tour least."""
    A, B = W, np.roll(W, -1, axis=0)
    cost = np.linalg.norm(A - q, axis=1) + np.linalg.norm(B - q, axis=1)
    cost -= np.linalg.norm(B - A, axis=1)
    k = int(np.argmin(cost))
    return np.vstack([W[: k + 1], q[None, :], W[k + 1 :]])


def plan_paths(
    doc: Mapping[str, Any],
    n_robots: int,
    *,
    style: str = "loop",
    seed: int = 0,
    improve: int = 0,
    base_dir: Any = None,
) -> PlannedPaths:
    """Plan one closed path per robot and return the complete, solved scenario.

    Parameters
    ----------
    doc : mapping
        A scenario document (as parsed from YAML/TOML/JSON) whose robots may omit ``path``
        (and ``start``); robots are used in order and repeated (``name-2``, ...) up to
        ``n_robots``. Speed ``overrides`` are refused (they refer to a given path).
    n_robots : int
        Number of robots, >= 1.
    style : {"loop", "lanes"}
    seed : int
        Seed of the partition's start and of the tour heuristics.
    improve : int
        Budget of improvement moves (each one margin LP); 0 for none.
    base_dir : path-like, optional
        Folder for relative file names in ``doc``.

    Raises
    ------
    InputError
        Bad ``n_robots``/``style``/robots (CLI exit 2).
    InfeasibleError
        When some point stays uncovered after repair (CLI exit 3).
    """
    from persimon.controllers import solve
    from persimon.errors import InfeasibleError

    if not isinstance(n_robots, int) or n_robots < 1:
        msg = f"--robots must be an integer >= 1 (got {n_robots!r})"
        raise InputError(msg)
    if style not in STYLES:
        msg = f"--style must be one of {', '.join(STYLES)} (got {style!r})"
        raise InputError(msg)
    robots = _robot_templates(doc, n_robots)
    notes: list[str] = []
    # The points and the robots' numbers, built once with placeholder loops (any path does:
    # only the points, productions, footprints and consumptions are read).
    probe_doc = dict(doc)
    probe_doc["robots"] = [
        {
            **r,
            "path": {"waypoints": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]},
            "speed": {k: v for k, v in r.get("speed", {}).items() if k != "lateral_acceleration"}
            if isinstance(r.get("speed"), dict)
            else r.get("speed"),
        }
        for r in robots
    ]
    probe = _build(probe_doc, base_dir)
    xy = np.asarray(probe.points.xy, dtype=np.float64)
    p = np.asarray(probe.points.production, dtype=np.float64)
    rho = np.array([r.footprint_radius for r in probe.robots])
    c = np.array([float(np.mean(r.consumption)) for r in probe.robots])
    # Production-weighted, with a floor so regions of low production still count as area.
    load = p + 0.1 * float(np.mean(p)) + 1e-12

    def assemble(ws: list[FloatArray]) -> tuple[dict[str, Any], Any]:
        out = dict(doc)
        out["robots"] = [{**r, "path": _path_spec(r, w)} for r, w in zip(robots, ws, strict=True)]
        return out, _build(out, base_dir)

    def candidate(s: int) -> tuple[Any, ...]:
        part = (
            balanced_partition(xy, load, capacity(c, rho), seed=s)
            if n_robots > 1
            else np.zeros(xy.shape[0], dtype=np.intp)
        )
        tours = []
        for k in range(n_robots):
            mine = xy[part == k]
            if style == "lanes":
                tours.append(lanes_tour(mine, 1.5 * rho[k]))
            else:
                tours.append(loop_tour(mine, np.sqrt(2.0) * rho[k], p[part == k], seed=s))
        out_doc, sc = assemble(tours)
        repaired = 0
        for _ in range(_REPAIR_ROUNDS):
            miss = uncovered_points(sc)
            if miss.size == 0:
                break
            for i in miss:
                k = int(part[i])
                tours[k] = _insert(tours[k], xy[i])
            repaired += int(miss.size)
            out_doc, sc = assemble(tours)
        miss = uncovered_points(sc)
        if miss.size:
            msg = (
                f"after {_REPAIR_ROUNDS} repair rounds {miss.size} points are still uncovered "
                f"(first {sc.points.label(int(miss[0]))}); use more robots or larger footprints"
            )
            raise InfeasibleError(msg, points=tuple(int(i) for i in miss))
        zones: tuple[Any, ...] = ()
        n_zones = 0
        if n_robots > 1:
            from persimon.avoidance import find_zones

            try:
                zones = tuple(find_zones(sc))
                n_zones = len(zones)
            except PersimonError as e:
                notes.append(f"seed {s}: collision zones: {e}")
                n_zones = 10**9
        sol = solve(sc)
        key = (n_zones, -float(sol.stability_margin))
        return key, part, tours, out_doc, sc, zones, repaired, sol

    # Crossings are avoided where possible: of a few partitions (seeds), keep the one whose
    # paths share the fewest collision zones, then the one with the highest margin.
    tries = [candidate(seed + k) for k in range(_ATTEMPTS if n_robots > 1 else 1)]
    _, part, tours, out_doc, sc, zones, repaired, sol = min(tries, key=lambda t: t[0])
    if repaired:
        notes.append(f"inserted {repaired} uncovered points as waypoints")
    margin = float(sol.stability_margin)
    history = [margin]
    if improve > 0:
        tours, out_doc, sc, sol, history = _improve(
            tours, assemble, sc, sol, improve, rho, xy, part
        )
        margin = float(sol.stability_margin)
    if improve > 0 and n_robots > 1:
        from persimon.avoidance import find_zones

        try:
            zones = tuple(find_zones(sc))
        except PersimonError as e:
            notes.append(f"collision zones: {e}")
    return PlannedPaths(out_doc, sc, margin, part, zones, history, notes)


def _improve(
    tours: list[FloatArray],
    assemble: Any,
    sc: Any,
    sol: Any,
    budget: int,
    rho: FloatArray,
    xy: FloatArray,
    part: NDArray[np.intp],
) -> tuple[list[FloatArray], dict[str, Any], Any, Any, list[float]]:
    """Move the waypoint nearest to a binding point towards it; keep moves that raise B.

    The binding points are where the LP's margin constraint is tight (their dual values are
    positive), so more coverage there is what can raise the optimum. Each trial is one
    margin LP; a move is kept only if the recomputed margin is strictly higher and every
    point stays covered, so the margin never drops.
    """
    from persimon.controllers import solve

    best_doc = None
    history = [float(sol.stability_margin)]
    tried: set[tuple[int, int]] = set()
    for _ in range(budget):
        cand = [int(i) for i in np.asarray(sol.binding)]
        move = None
        for i in cand:
            k = int(part[i])
            j = int(np.argmin(np.linalg.norm(tours[k] - xy[i], axis=1)))
            if (k, j) not in tried:
                move = (i, k, j)
                break
        if move is None:
            break
        i, k, j = move
        tried.add((k, j))
        trial = [t.copy() for t in tours]
        step = xy[i] - trial[k][j]
        dist = float(np.linalg.norm(step))
        if dist < 1e-9:
            continue
        trial[k][j] = trial[k][j] + step * min(1.0, 0.5 * float(rho[k]) / dist)
        try:
            doc2, sc2 = assemble(trial)
        except PersimonError:
            continue
        if uncovered_points(sc2).size:
            continue
        sol2 = solve(sc2)
        if float(sol2.stability_margin) > float(sol.stability_margin):
            tours, sc, sol, best_doc = trial, sc2, sol2, doc2
            history.append(float(sol.stability_margin))
    if best_doc is None:
        best_doc, sc = assemble(tours)
    return tours, best_doc, sc, sol, history
