"""Closed tours through one robot's part: boustrophedon lanes, or a TSP through cells.

Both return the waypoints of a closed polyline (the last joins the first). They only decide
the route; :mod:`persimon.planning._plan` checks coverage on the built path and repairs it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["cell_centres", "lanes_tour", "loop_tour", "tsp_order"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _axes(X: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centre and principal axes (rows) of the points: lanes run along the longer extent."""
    mu = X.mean(axis=0)
    if X.shape[0] < 2:
        return mu, np.eye(2)
    _, _, vt = np.linalg.svd(X - mu, full_matrices=False)
    R = vt if vt.shape == (2, 2) else np.eye(2)
    return mu, R


def lanes_tour(xy: ArrayLike, spacing: float) -> FloatArray:
    """Boustrophedon lanes ``spacing`` apart over the points, joined into one closed loop.

    The lanes run along the principal axis. Going out on the even lanes and back on the odd
    ones (each serpentine) closes the loop without a long return leg; every lane spans the
    points within half a spacing of it.

    Parameters
    ----------
    xy : array_like, shape (N, 2)
    spacing : float
        Lane spacing (m); below twice the footprint radius, so footprints on neighbouring
        lanes overlap and every point between them is covered.

    Returns
    -------
    ndarray, shape (M, 2)
        Waypoints (m).
    """
    X = np.asarray(xy, dtype=np.float64)
    mu, R = _axes(X)
    U = (X - mu) @ R.T  # u along the long axis, v across
    v0, v1 = float(U[:, 1].min()), float(U[:, 1].max())
    n = max(1, int(np.ceil((v1 - v0) / spacing - 1e-9)))
    if n > 1 and n % 2:
        # An even number of lanes closes the loop at the side it started from (out on the
        # even lanes, back on the odd ones); the lanes come a little closer instead.
        n += 1
    spacing = (v1 - v0) / n if n > 1 else spacing
    lanes = []
    for k in range(n):
        lo = v0 + k * spacing
        hi = lo + spacing
        m = (U[:, 1] >= lo - 1e-9) & (U[:, 1] <= hi + 1e-9)
        if not m.any():
            continue
        u = U[m, 0]
        lanes.append((0.5 * (lo + hi), float(u.min()), float(u.max())))
    if len(lanes) == 1:  # one lane: a thin loop around it
        v, a, b = lanes[0]
        half = 0.25 * spacing
        lanes = [(v - half, a, b), (v + half, a, b)]
    order = list(range(0, len(lanes), 2)) + [k for k in range(len(lanes) - 1, 0, -1) if k % 2]
    pts: list[tuple[float, float]] = []
    for k in order:
        v, a, b = lanes[k]
        # Enter each lane at the end nearer to where the previous one left off.
        if pts and abs(pts[-1][0] - b) < abs(pts[-1][0] - a):
            pts += [(b, v), (a, v)]
        else:
            pts += [(a, v), (b, v)]
    W = np.asarray(pts, dtype=np.float64) @ R + mu
    return _dedupe(W)


def _dedupe(W: FloatArray) -> FloatArray:
    keep = np.ones(W.shape[0], dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(W, axis=0)) > 1e-9, axis=1)
    return W[keep]


def cell_centres(xy: ArrayLike, cell: float, weight: ArrayLike | None = None) -> FloatArray:
    """Centres of the square cells of side ``cell`` that hold points.

    Each centre is the (weighted) mean of its points, so a tour through the centres passes
    over the points themselves (and over the hot part of a cell when weighted).
    """
    X = np.asarray(xy, dtype=np.float64)
    w = np.ones(X.shape[0]) if weight is None else np.asarray(weight, dtype=np.float64) + 1e-12
    key = np.floor((X - X.min(axis=0)) / cell).astype(np.int64)
    _, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    k = int(inv.max()) + 1
    sw = np.bincount(inv, weights=w, minlength=k)
    cx = np.bincount(inv, weights=w * X[:, 0], minlength=k) / sw
    cy = np.bincount(inv, weights=w * X[:, 1], minlength=k) / sw
    return np.column_stack([cx, cy])


def _two_opt(D: FloatArray, order: list[int], budget: int = 200_000) -> list[int]:
    """Improve a closed tour by 2-opt moves (segment reversals) until none helps."""
    n = len(order)
    tour = np.array(order)
    improved = True
    checks = 0
    while improved and checks < budget:
        improved = False
        for i in range(n - 1):
            a, b = tour[i], tour[i + 1]
            j = np.arange(i + 2, n if i > 0 else n - 1)
            if j.size == 0:
                continue
            c, d = tour[j], tour[(j + 1) % n]
            gain = D[a, b] + D[c, d] - D[a, c] - D[b, d]
            checks += j.size
            k = int(np.argmax(gain))
            if gain[k] > 1e-12:
                jj = int(j[k])
                tour[i + 1 : jj + 1] = tour[i + 1 : jj + 1][::-1]
                improved = True
    return [int(t) for t in tour]


def tsp_order(P: ArrayLike, *, seed: int = 0, time_limit_s: float | None = None) -> list[int]:
    """A short closed tour through the points ``P`` (K, 2): visiting order of the indices.

    OR-Tools' routing solver (cheapest arc, then greedy descent to a local optimum, so the
    tour is reproducible; ``time_limit_s`` only caps a runaway search, by default 10 s) when
    the optional ``ortools`` package is installed (``persimon[plan]``), else nearest
    neighbour from a seeded start followed by 2-opt.
    """
    X = np.asarray(P, dtype=np.float64)
    n = X.shape[0]
    if time_limit_s is None:
        time_limit_s = 10.0
    if n <= 3:
        return list(range(n))
    D = np.linalg.norm(X[:, None, :] - X[None, :, :], axis=2)
    try:
        from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    except ImportError:
        pywrapcp = None
    if pywrapcp is not None:
        # Integer arc costs (the routing solver's), at a millionth of the largest distance.
        Di = np.rint(D * (1e6 / max(float(D.max()), 1e-12))).astype(np.int64)
        manager = pywrapcp.RoutingIndexManager(n, 1, 0)
        routing = pywrapcp.RoutingModel(manager)

        def cost(i: int, j: int) -> int:
            return int(Di[manager.IndexToNode(i), manager.IndexToNode(j)])

        routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(cost))
        params = pywrapcp.DefaultRoutingSearchParameters()
        params.first_solution_strategy = (
            routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
        )
        # Greedy descent stops at a local optimum of OR-Tools' move set (2-opt, or-opt,
        # relocate, ...): the same tour on every machine, unlike a time-limited
        # metaheuristic. The time limit only guards against a runaway search.
        params.local_search_metaheuristic = (
            routing_enums_pb2.LocalSearchMetaheuristic.GREEDY_DESCENT
        )
        params.time_limit.FromMilliseconds(int(1000 * time_limit_s))
        sol = routing.SolveWithParameters(params)
        if sol is not None:
            out, idx = [], routing.Start(0)
            while not routing.IsEnd(idx):
                out.append(manager.IndexToNode(idx))
                idx = sol.Value(routing.NextVar(idx))
            return out
    rng = np.random.default_rng(seed)
    start = int(rng.integers(n))
    seen = np.zeros(n, dtype=bool)
    order = [start]
    seen[start] = True
    for _ in range(n - 1):
        d = np.where(seen, np.inf, D[order[-1]])
        nxt = int(np.argmin(d))
        order.append(nxt)
        seen[nxt] = True
    return _two_opt(D, order)


def loop_tour(
    xy: ArrayLike, cell: float, weight: ArrayLike | None = None, *, seed: int = 0
) -> FloatArray:
    """A TSP tour through the centres of the footprint-sized cells that hold points."""
    C = cell_centres(xy, cell, weight)
    if C.shape[0] < 3:
        # Too few cells for a loop: a small triangle around them.
        c = C.mean(axis=0)
        r = 0.3 * cell
        ang = np.array([0.0, 2.1, 4.2])
        return np.column_stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)])
    return C[tsp_order(C, seed=seed)]
