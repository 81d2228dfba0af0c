"""Collision zones: the stretches of paths where two robots could come too close.

For robots ``r ≠ r'`` with clearance ``d = body_r + body_r' + safety_distance``, the conflict
set on path ``r`` is ``{s : dist(γ_r(s), γ_r') < d}``. It is computed exactly on the polylines,
segment against segment (:func:`~persimon.avoidance._polyline.segment_capsule_intervals`),
so a self-crossing path never confuses two passes through the same place.

Merging (theory §5), in this order and repeated until nothing changes:

1. along each path, conflict pieces (against any other robot) whose gap is shorter than the
   robot's braking distance ``D_r`` are joined into one stretch, so every stop point
   (``entry - D_r``) lies outside every stretch of that robot;
2. stretches that conflict (some point of one is within clearance of some point of the other)
   are linked; a zone is a connected component of that graph;
3. a zone holding several stretches of the same robot is replaced, for that robot, by the
   shortest cyclic arc covering them (one entry, one exit per robot and zone), which may in
   turn touch other stretches (back to 1).

A stretch that covers the whole loop of a robot (the robot is always within clearance of
some other path) cannot be handled by stop-and-go and is reported as a
:class:`~persimon.errors.ScenarioError`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.avoidance._polyline import as_vertices, cumulative, segment_pair_intervals
from persimon.errors import ScenarioError, SolutionFileError

__all__ = [
    "ZONES_FORMAT",
    "Zone",
    "ZoneMember",
    "braking_distance",
    "clearances",
    "find_zones",
    "find_zones_on_paths",
    "zones_from_json",
    "zones_to_json",
]

FloatArray = NDArray[np.float64]

#: ``format`` tag of a zone file; bump ``version`` on any incompatible change.
ZONES_FORMAT = "persimon-zones"
_VERSION = 1

#: Gaps shorter than the braking distance plus this many metres are merged (rounding guard).
_GAP_EPS = 1e-9


@dataclass(frozen=True)
class ZoneMember:
    """One robot's stretch of a zone.

    Attributes
    ----------
    name : str
        Robot name.
    entry : float
        Arc length (m) where the robot enters the zone, in ``[0, L)``.
    exit : float
        Arc length (m) where it leaves, unwrapped: ``entry < exit <= entry + L`` (``exit > L``
        for a zone across the wrap-around point ``s = 0``).
    stop : float
        Stop (request) point in ``[0, L)``: ``entry - D`` modulo ``L`` with the braking
        distance ``D = v_max² / (2 a) + v_max · latency``; it lies outside every zone of the
        robot.
    """

    name: str
    entry: float
    exit: float
    stop: float

    @property
    def length(self) -> float:
        """Length of the stretch in metres."""
        return self.exit - self.entry


@dataclass(frozen=True)
class Zone:
    """A collision zone: at most one of its member robots may be inside at any time.

    Attributes
    ----------
    id : int
        Zero-based index in the zone table.
    members : tuple of ZoneMember
        One stretch per robot (at least two robots), in scenario order.
    """

    id: int
    members: tuple[ZoneMember, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """Member robot names in scenario order."""
        return tuple(m.name for m in self.members)

    def member(self, name: str) -> ZoneMember:
        """The stretch of robot ``name`` (KeyError if it is not a member)."""
        for m in self.members:
            if m.name == name:
                return m
        raise KeyError(name)


def braking_distance(v_max: float, deceleration: float, latency: float) -> float:
    """Distance (m) covered from the decision to stop until standstill.

    ``v² / (2 a) + v · latency``: the robot keeps going at ``v`` for the reaction latency, then
    brakes at constant deceleration ``a``.

    Examples
    --------
    >>> braking_distance(1.0, 1.0, 0.1)    # 0.5 m braking + 0.1 m during the latency
    0.6
    """
    return float(v_max * v_max / (2.0 * deceleration) + v_max * latency)


# --------------------------------------------------------------------------- cyclic intervals


def _merge_cyclic(intervals: list[tuple[float, float]], gap: float, L: float
                  ) -> list[tuple[float, float]]:
    """Union of arcs on a circle of length ``L``, joining arcs whose gap is below ``gap``.

    Arcs are ``(start, end)`` with ``start < end <= start + L``; the result is sorted by
    ``start`` in ``[0, L)``. A result equal to the whole loop is ``[(0, L)]``.
    """
    if not intervals:
        return []
    arcs = sorted(((a % L, a % L + (b - a)) for a, b in intervals), key=lambda x: x[0])
    out: list[list[float]] = []
    for a, b in arcs:
        if out and a - out[-1][1] < gap + _GAP_EPS:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    # Arcs may run past L; fold them onto the first ones, possibly several times.
    changed = True
    while changed and len(out) > 1:
        changed = False
        last = out[-1]
        first = out[0]
        if first[0] + L - last[1] < gap + _GAP_EPS:
            last[1] = max(last[1], first[1] + L)
            out.pop(0)
            changed = True
    if len(out) == 1:
        a, b = out[0]
        if b - a >= L - gap - _GAP_EPS:
            return [(0.0, L)]
    return [(a, b) for a, b in out]


def _contains(arc: tuple[float, float], s: float, L: float) -> bool:
    a, b = arc
    return a <= s <= b or a <= s + L <= b


def _covering_arc(arcs: Sequence[tuple[float, float]], L: float) -> tuple[float, float]:
    """Shortest arc of the circle covering every arc in ``arcs`` (drop the largest gap)."""
    arcs = sorted(arcs)
    best_gap, best_i = -math.inf, 0
    for i, (_a, b) in enumerate(arcs):
        nxt = arcs[(i + 1) % len(arcs)][0] + (L if i + 1 == len(arcs) else 0.0)
        if nxt - b > best_gap:
            best_gap, best_i = nxt - b, i
    start = arcs[(best_i + 1) % len(arcs)][0]
    end = arcs[best_i][1]
    if end <= start:
        end += L
    return start % L, start % L + (end - start)


# --------------------------------------------------------------------------- zone search


def find_zones_on_paths(
    names: Sequence[str],
    paths: Sequence[object],
    body_radii: ArrayLike,
    safety_distance: float,
    braking: ArrayLike,
    heights: Sequence[tuple[float, float]] | None = None,
) -> tuple[Zone, ...]:
    """Collision zones of robots on closed polylines.

    ``heights`` gives per robot ``(altitude, half_height)`` in metres: the vertical extent of
    its exclusion ellipsoid. Two robots whose extents do not overlap
    (``|h_r − h_q| >= hh_r + hh_q``) never conflict, so their crossings are not zones.

    Parameters
    ----------
    names : sequence of str, length n
        Robot names (unique).
    paths : sequence of path objects or (M_r, 2) arrays, length n
        Closed polylines (anything with ``vertices``), metres.
    body_radii : array_like, shape (n,)
        Body radius of each robot, metres.
    safety_distance : float
        Extra clearance between bodies, metres.
    braking : array_like, shape (n,)
        Braking distance ``D_r`` of each robot (:func:`braking_distance`), metres.

    Returns
    -------
    tuple of Zone
        Sorted by the first member's robot index, then by its entry.

    Raises
    ------
    ScenarioError
        If a robot is within clearance of other paths along its whole loop (or so nearly
        that no stop point fits): stop-and-go cannot separate it.

    Examples
    --------
    Two unit-speed robots on squares crossing at right angles (clearance 0.2 + 0.2 + 0.1):

    >>> a = [[-2, 0], [2, 0], [2, -3], [-2, -3]]
    >>> b = [[0, -1], [0, 3], [3, 3], [3, -1]]
    >>> zones = find_zones_on_paths(["a", "b"], [a, b], [0.2, 0.2], 0.1, [0.6, 0.6])
    >>> for z in zones:   # closed curves cross an even number of times
    ...     print(z.id, [(m.name, m.entry, m.exit, round(m.stop, 6)) for m in z.members])
    0 [('a', 1.5, 2.5, 0.9), ('b', 0.5, 1.5, 13.9)]
    1 [('a', 4.5, 5.5, 3.9), ('b', 11.5, 12.5, 10.9)]
    """
    n = len(names)
    verts = [as_vertices(p) for p in paths]
    cums = [cumulative(v) for v in verts]
    Ls = [float(c[-1]) for c in cums]
    radii = np.asarray(body_radii, dtype=np.float64)
    D = np.asarray(braking, dtype=np.float64)

    raw: list[list[tuple[float, float]]] = [[] for _ in range(n)]
    # One link per conflicting segment pair: a point inside each of the two pieces.
    links: list[tuple[int, float, int, float]] = []
    for r in range(n):
        for q in range(r + 1, n):
            if heights is not None and (abs(heights[r][0] - heights[q][0])
                                        >= heights[r][1] + heights[q][1]):
                continue  # one flies above the other's exclusion ellipsoid
            d = float(radii[r] + radii[q] + safety_distance)
            for k, kq, lo_r, hi_r, lo_q, hi_q in _conflicts(verts[r], verts[q], d):
                a_r, b_r = cums[r][k] + lo_r, cums[r][k] + hi_r
                a_q, b_q = cums[q][kq] + lo_q, cums[q][kq] + hi_q
                raw[r].append((float(a_r), float(b_r)))
                raw[q].append((float(a_q), float(b_q)))
                links.append((r, 0.5 * float(a_r + b_r), q, 0.5 * float(a_q + b_q)))

    stretches = [_merge_cyclic(raw[r], float(D[r]), Ls[r]) for r in range(n)]
    while True:
        _check_whole_loop(stretches, names, Ls)
        comps = _components(stretches, links, Ls)
        collapse = _first_collapse(comps)
        if collapse is None:
            break
        # Replace the robot's stretches in this zone by their covering arc; the indices of
        # every other component are stale afterwards, so recompute them.
        r, idx = collapse
        span = _covering_arc([stretches[r][i] for i in idx], Ls[r])
        stretches[r] = _merge_cyclic([*stretches[r], span], float(D[r]), Ls[r])

    zones: list[tuple[tuple[int, float], tuple[ZoneMember, ...]]] = []
    for comp in comps:
        members = []
        for r, i in sorted(comp):
            a, b = stretches[r][i]
            stop = (a - float(D[r])) % Ls[r]
            members.append(ZoneMember(str(names[r]), float(a), float(b), float(stop)))
        first = min(comp)
        zones.append(((first[0], stretches[first[0]][first[1]][0]), tuple(members)))
    zones.sort(key=lambda z: z[0])
    return tuple(Zone(i, m) for i, (_, m) in enumerate(zones))


#: Segment pairs screened at once by the bounding-box test (memory bound).
_BLOCK_PAIRS = 200_000


def _conflicts(va: FloatArray, vq: FloatArray, d: float
               ) -> list[tuple[int, int, float, float, float, float]]:
    """Conflicting segment pairs of two polylines with both pieces.

    Returns ``(k, k', lo_r, hi_r, lo_q, hi_q)``: the part ``[lo_r, hi_r]`` of segment ``k`` of
    A within ``d`` of segment ``k'`` of B, and ``[lo_q, hi_q]`` of ``k'`` within ``d`` of
    ``k``. Every point of the first has its closest point of segment ``k'`` within ``d`` of
    segment ``k``, i.e. inside the second: the two pieces conflict. A bounding-box test
    (blockwise, to bound memory) keeps only pairs that can be closer than ``d``.
    """
    ea, eq = np.roll(va, -1, axis=0), np.roll(vq, -1, axis=0)
    q_lo = np.minimum(vq, eq) - d
    q_hi = np.maximum(vq, eq) + d
    step = max(1, _BLOCK_PAIRS // max(1, vq.shape[0]))
    ks, kqs = [], []
    for k0 in range(0, va.shape[0], step):
        sa, se = va[k0:k0 + step], ea[k0:k0 + step]
        a_lo, a_hi = np.minimum(sa, se), np.maximum(sa, se)
        near = np.all((a_lo[:, None, :] <= q_hi[None]) & (a_hi[:, None, :] >= q_lo[None]),
                      axis=2)
        k, kq = np.nonzero(near)
        ks.append(k + k0)
        kqs.append(kq)
    k = np.concatenate(ks)
    kq = np.concatenate(kqs)
    lo_r, hi_r = segment_pair_intervals(va[k], ea[k], vq[kq], eq[kq], d)
    lo_q, hi_q = segment_pair_intervals(vq[kq], eq[kq], va[k], ea[k], d)
    ok = (hi_r > lo_r) & (hi_q > lo_q)
    return list(zip(k[ok].tolist(), kq[ok].tolist(), lo_r[ok].tolist(), hi_r[ok].tolist(),
                    lo_q[ok].tolist(), hi_q[ok].tolist(), strict=True))


def _first_collapse(comps: list[list[tuple[int, int]]]) -> tuple[int, list[int]] | None:
    """A robot with several stretches in one component, and their indices (or None)."""
    for comp in comps:
        by_robot: dict[int, list[int]] = {}
        for r, i in comp:
            by_robot.setdefault(r, []).append(i)
        for r, idx in by_robot.items():
            if len(idx) > 1:
                return r, idx
    return None


def _check_whole_loop(stretches: list[list[tuple[float, float]]], names: Sequence[str],
                      Ls: Sequence[float]) -> None:
    for r, arcs in enumerate(stretches):
        if len(arcs) == 1 and arcs[0][1] - arcs[0][0] >= Ls[r]:
            msg = (
                f"robot {names[r]!r} is within collision clearance of another robot's path "
                f"along its whole loop (or leaves no room for a stop point one braking "
                f"distance before a zone); stop-and-go avoidance needs stretches where it is "
                f"clear of every other path — move the paths apart or reduce body_radius / "
                f"safety_distance / the maximum speed"
            )
            raise ScenarioError(msg)


def _components(stretches: list[list[tuple[float, float]]],
                links: list[tuple[int, float, int, float]], Ls: Sequence[float]
                ) -> list[list[tuple[int, int]]]:
    """Connected components of stretches linked by conflicting segment pairs."""
    nodes = [(r, i) for r, arcs in enumerate(stretches) for i in range(len(arcs))]
    parent = {node: node for node in nodes}

    def find(x: tuple[int, int]) -> tuple[int, int]:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    def locate(r: int, s: float) -> tuple[int, int]:
        for i, arc in enumerate(stretches[r]):
            if _contains(arc, s, Ls[r]):
                return (r, i)
        msg = f"internal error: conflict point s = {s} of robot {r} lies in no stretch"
        raise AssertionError(msg)

    for r, s_r, q, s_q in links:
        a = find(locate(r, s_r))
        b = find(locate(q, s_q))
        if a != b:
            parent[a] = b
    comps: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for node in nodes:
        comps.setdefault(find(node), []).append(node)
    return list(comps.values())


def find_zones(scenario: Any) -> tuple[Zone, ...]:
    """Collision zones of a :class:`~persimon.scenario.Scenario`.

    Uses each robot's ``path``, ``body_radius`` and the largest ``speed.v_max`` on its path
    for the braking distance, and ``scenario.avoidance`` (``safety_distance``,
    ``braking_deceleration``, ``reaction_latency``). See :func:`find_zones_on_paths`.
    """
    from persimon.avoidance._supervisor import braking_of

    av = scenario.avoidance
    robots = scenario.robots
    # The stop point lies one braking distance at the robot's braking limit (speed block or
    # robot model, else braking_deceleration) plus the reaction latency before the entry.
    brk = braking_of(scenario)
    D = [
        braking_distance(robot_vmax(r), brk[r.name].deceleration, float(av.reaction_latency))
        for r in robots
    ]
    heights = []
    for r in robots:
        model = getattr(r, "model", None)
        if model is None:
            heights.append((0.0, float(r.body_radius)))
        else:
            heights.append((float(model.altitude), float(model.half_height(r.body_radius))))
    return find_zones_on_paths(
        [r.name for r in robots],
        [r.path for r in robots],
        [float(r.body_radius) for r in robots],
        float(av.safety_distance),
        D,
        heights,
    )


def robot_vmax(robot: Any) -> float:
    """Largest speed limit (m/s) of a scenario robot anywhere on its path."""
    return float(np.max(np.asarray(robot.speed.v_max, dtype=np.float64)))


def clearances(scenario: Any) -> dict[tuple[str, str], float]:
    """Clearance ``body_r + body_r' + safety`` (m) for every robot pair ``(r, r')``, r before r'.

    This is the distance the supervisor keeps between the two centres.
    """
    rs = scenario.robots
    safety = float(scenario.avoidance.safety_distance)
    return {
        (a.name, b.name): float(a.body_radius) + float(b.body_radius) + safety
        for i, a in enumerate(rs)
        for b in rs[i + 1:]
    }


# --------------------------------------------------------------------------- JSON


def zones_to_json(zones: Sequence[Zone], *, clearance: Mapping[tuple[str, str], float]
                  | None = None) -> dict[str, Any]:
    """The zone table as a JSON-ready dict (format in ``docs/avoidance.md``).

    Examples
    --------
    >>> z = Zone(0, (ZoneMember("a", 1.0, 2.0, 0.4), ZoneMember("b", 3.0, 4.0, 2.4)))
    >>> doc = zones_to_json([z])
    >>> doc["zones"][0]["robots"][1]
    {'name': 'b', 'entry': 3.0, 'exit': 4.0, 'stop': 2.4}
    >>> zones_from_json(doc) == (z,)
    True
    """
    return {
        "format": ZONES_FORMAT,
        "version": _VERSION,
        "clearance": [
            {"robots": [a, b], "distance": float(d)}
            for (a, b), d in (clearance or {}).items()
        ],
        "zones": [
            {
                "id": z.id,
                "robots": [
                    {"name": m.name, "entry": m.entry, "exit": m.exit, "stop": m.stop}
                    for m in z.members
                ],
            }
            for z in zones
        ],
    }


def zones_from_json(doc: Mapping[str, Any] | str) -> tuple[Zone, ...]:
    """Read a zone table written by :func:`zones_to_json` (a dict or JSON text).

    Raises
    ------
    SolutionFileError
        If the document is not a zone table (the message names the field).
    """
    if isinstance(doc, str):
        try:
            doc = json.loads(doc)
        except json.JSONDecodeError as e:
            msg = f"zone file is not valid JSON: {e}"
            raise SolutionFileError(msg) from e
    if not isinstance(doc, Mapping) or doc.get("format") != ZONES_FORMAT:
        msg = f"zone file: format must be {ZONES_FORMAT!r} (got {dict(doc).get('format')!r})" \
            if isinstance(doc, Mapping) else "zone file must be a JSON object"
        raise SolutionFileError(msg)
    out = []
    try:
        for i, z in enumerate(doc["zones"]):
            members = []
            for j, m in enumerate(z["robots"]):
                entry, ex, stop = float(m["entry"]), float(m["exit"]), float(m["stop"])
                if not (math.isfinite(entry) and math.isfinite(ex) and math.isfinite(stop)) \
                        or ex <= entry:
                    msg = (f"zones[{i}].robots[{j}]: exit must be a number > entry "
                           f"(got entry {entry}, exit {ex})")
                    raise SolutionFileError(msg)
                members.append(ZoneMember(str(m["name"]), entry, ex, stop))
            out.append(Zone(int(z["id"]), tuple(members)))
    except (KeyError, TypeError, ValueError) as e:
        if isinstance(e, SolutionFileError):
            raise
        msg = f"zone file: missing or invalid field ({e!r}); expected the table of zones_to_json"
        raise SolutionFileError(msg) from e
    return tuple(out)
