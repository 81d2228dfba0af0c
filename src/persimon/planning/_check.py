"""A design check of a scenario before any solve: what will fail, where, and why.

Each finding is computed from the geometry and the limits alone (coverage arcs, the
best-alone bound of the controllers, the collision zones), so it names the points and
stretches to change before an LP is ever built.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon.errors import PersimonError

__all__ = ["CheckItem", "DesignCheck", "check_design", "uncovered_points", "zone_share"]

IntArray = NDArray[np.intp]

#: How many points or stretches one row of the table lists before "and K more".
MAX_LISTED = 5


@dataclass(frozen=True)
class CheckItem:
    """One row of the check.

    Attributes
    ----------
    name : str
        What was checked.
    ok : bool
        False: the scenario will fail (or drive something else than planned) because of it.
    detail : str
        The finding, with numbers and units.
    points : tuple of int
        The points it concerns (for drawing), if any.
    warn : bool
        Passed, but worth a look (printed as ``warn``; does not change the exit status).
    """

    name: str
    ok: bool
    detail: str
    points: tuple[int, ...] = ()
    warn: bool = False


@dataclass(frozen=True)
class DesignCheck:
    """Result of :func:`check_design`: the rows, and the points to draw."""

    items: tuple[CheckItem, ...]
    uncovered: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    unstabilisable: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))

    @property
    def ok(self) -> bool:
        """True when no row failed."""
        return all(i.ok for i in self.items)


def _listed(scenario: Any, idx: IntArray) -> str:
    names = ", ".join(scenario.points.label(int(i)) for i in idx[:MAX_LISTED])
    more = f" and {idx.size - MAX_LISTED} more" if idx.size > MAX_LISTED else ""
    return names + more


def _union_length(intervals: list[tuple[float, float]], L: float) -> float:
    """Length of the union of arcs ``[a, b]`` on a loop of length ``L`` (b may exceed L)."""
    pieces = []
    for a0, b0 in intervals:
        if b0 - a0 >= L:
            return L
        a, b = a0 % L, a0 % L + (b0 - a0)
        if b > L:
            pieces += [(a, L), (0.0, b - L)]
        else:
            pieces.append((a, b))
    pieces.sort()
    total, end = 0.0, -np.inf
    for a, b in pieces:
        if a > end:
            total += b - a
            end = b
        elif b > end:
            total += b - end
            end = b
    return min(total, L)


def zone_share(scenario: Any, zones: Any) -> dict[str, float]:
    """Share of each robot's path (0..1) that lies inside a collision zone."""
    out = {}
    for robot in scenario.robots:
        arcs = [
            (float(m.entry), float(m.exit))
            for z in zones
            for m in z.members
            if m.name == robot.name
        ]
        out[robot.name] = _union_length(arcs, robot.length) / robot.length if arcs else 0.0
    return out


def _counts(scenario: Any) -> NDArray[np.int64]:
    """Coverage arcs per robot and point, shape (R, N)."""
    n = len(scenario.points)
    return np.array([np.asarray(a.counts()) for a in scenario.coverage()]).reshape(-1, n)


def uncovered_points(scenario: Any) -> IntArray:
    """Indices of the points with production ``p > 0`` that no robot's footprint covers."""
    p = np.asarray(scenario.points.production, dtype=np.float64)
    return np.flatnonzero((p > 0) & (_counts(scenario).sum(axis=0) == 0)).astype(np.intp)


def _inside(s: float, entry: float, exit_: float, L: float) -> bool:
    return (s - entry) % L <= (exit_ - entry) % L


def check_design(scenario: Any, tolerances: Mapping[str, float] | None = None) -> DesignCheck:
    """Check a scenario for what will make solving or driving it fail.

    Rows (each ``ok`` or not):

    * **coverage**: points with production ``p > 0`` that no robot's footprint ever covers;
    * **stabilisable alone**: points no controller can stabilise, even with every robot at its
      slowest on the point and fastest elsewhere (``controllers`` best-alone bound, theory §2);
    * **collision zones**: the share of each path inside a zone and the worst-case waiting per
      lap it implies for *any* controller within the limits (holding times at ``v_min``); a
      failure only if the paths are within clearance all along;
    * **starts**: robots that start inside a zone (the supervisor assumes they start outside);
    * **braking** (a warning, never a failure): speed-limit stretches and basis cells shorter
      than the distance needed to brake from ``v_max`` to ``v_min`` (``speed.max_decel``, else
      the scenario's braking deceleration);
    * **smoothing**: paths whose sampling error exceeds the tolerance asked for
      (``tolerances`` by robot name, from the scenario file; skipped when not given).
    """
    from persimon.avoidance import find_zones, slowest_profiles, worst_case_waiting
    from persimon.controllers import ControlProblem, counted_points
    from persimon.controllers._diagnose import best_alone

    items: list[CheckItem] = []
    p = np.asarray(scenario.points.production, dtype=np.float64)
    counts = _counts(scenario)
    uncovered = uncovered_points(scenario)
    items.append(
        CheckItem(
            "coverage",
            uncovered.size == 0,
            f"every point with production is covered ({p.size} points)"
            if uncovered.size == 0
            else f"{uncovered.size} points with production are never covered: "
            f"{_listed(scenario, uncovered)}; move a path or enlarge a footprint",
            tuple(uncovered.tolist()),
        )
    )

    problem = ControlProblem.from_scenario(scenario)
    best, _ = best_alone(problem)
    total = best.sum(axis=0) - p
    counted = counted_points(problem)
    covered = counts.sum(axis=0) > 0
    weak = np.flatnonzero(counted & covered & (total <= 0)).astype(np.intp)
    weak = weak[np.argsort(total[weak])]
    headroom = float(np.min(total[counted & covered], initial=np.inf))
    items.append(
        CheckItem(
            "stabilisable alone",
            weak.size == 0,
            "every covered point can be stabilised (best alone: slowest on it, fastest "
            f"elsewhere; least headroom {headroom:.4g} "
            "field units/s)"
            if weak.size == 0
            else f"{weak.size} covered points cannot be stabilised by any controller, even "
            f"with every robot at its slowest over them: {_listed(scenario, weak)} (worst "
            f"Σ c τ/T − p = {float(total[weak[0]]):.4g} field units/s); lower v_min there, "
            "raise the consumption or add coverage",
            tuple(weak.tolist()),
        )
    )

    zones: Any = ()
    try:
        zones = find_zones(scenario) if len(scenario.robots) > 1 else ()
    except PersimonError as e:
        items.append(CheckItem("collision zones", False, str(e)))
        zones = None
    if zones is not None:
        share = zone_share(scenario, zones)
        if zones:
            wait = worst_case_waiting(zones, slowest_profiles(scenario))
            parts = ", ".join(
                f"{n} {share[n]:.0%} of its path, waiting ≤ {wait.get(n, 0.0):.3g} s/lap"
                for n in share
            )
            detail = f"{len(zones)} zones: {parts} (worst case for any controller, fcfs)"
        else:
            detail = "no collision zones"
        items.append(CheckItem("collision zones", True, detail))

        bad_start = [
            f"{m.name} (start {r.start:g} m inside zone {z.id}, {m.entry:.3g}..{m.exit:.3g} m)"
            for z in zones
            for m in z.members
            for r in scenario.robots
            if r.name == m.name and _inside(r.start, float(m.entry), float(m.exit), r.length)
        ]
        items.append(
            CheckItem(
                "starts",
                not bad_start,
                "every robot starts outside the collision zones"
                if not bad_start
                else "robots start inside a zone: " + "; ".join(bad_start)
                + "; move their start (robots[].start)",
            )
        )

    decel = float(scenario.avoidance.braking_deceleration)
    short = []
    for r in scenario.robots:
        d_r = getattr(r.speed, "max_decel", None)  # inf (per stretch) where not limited
        d_lim = float(np.min(d_r)) if d_r is not None else float("inf")
        d = d_lim if np.isfinite(d_lim) else decel
        vmax = float(np.max(r.speed.v_max))
        vmin = float(np.min(r.speed.v_min))
        need = (vmax**2 - vmin**2) / (2.0 * d)
        stretches = np.diff(np.asarray(r.speed.breakpoints, dtype=np.float64))
        if stretches.size > 1 and float(stretches.min()) < need:
            short.append(
                f"{r.name}: a speed-limit stretch of {float(stretches.min()):.3g} m < "
                f"{need:.3g} m"
            )
        count = getattr(r.basis, "count", None)
        if getattr(r.basis, "kind", "") == "rectangular" and count:
            cell = r.length / int(count)
            if cell < need:
                short.append(f"{r.name}: cells of {cell:.3g} m < {need:.3g} m ({count} cells)")
    # Never a failure: without acceleration limits the model changes speed instantly (a real
    # robot cannot), and with them solve plans ramps that span several cells (theory §8),
    # so a short cell is only a speed the robot may not reach there. Both are worth knowing.
    drivable = all(
        np.all(np.isfinite(getattr(r.speed, "max_decel", [np.inf]))) for r in scenario.robots
    )
    items.append(
        CheckItem(
            "braking",
            True,
            "every cell and speed-limit stretch is longer than the distance to brake from "
            "v_max to v_min"
            if not short
            else "; ".join(short)
            + " (braking from v_max to v_min): "
            + ("solve plans ramps across several cells there (the plan accounts for them)"
               if drivable else
               "the plan would change speed faster than a robot can; give speed.max_accel / "
               "max_decel so solve plans drivable ramps, or use fewer cells"),
            warn=bool(short),
        )
    )

    if tolerances is not None:
        over = [
            f"{r.name}: {r.path.source_error:.3g} m > {tolerances[r.name]:.3g} m"
            for r in scenario.robots
            if r.name in tolerances and float(r.path.source_error) > tolerances[r.name]
        ]
        worst = max(float(r.path.source_error) for r in scenario.robots)
        items.append(
            CheckItem(
                "smoothing",
                not over,
                f"every path is within its tolerance (largest error {worst:.3g} m)"
                if not over
                else "paths farther from their curve than asked: " + "; ".join(over),
            )
        )
    return DesignCheck(tuple(items), uncovered, weak)
