"""Split the points among robots: production-weighted and balanced by what each robot can do.

A robot with footprint radius ``ρ`` and consumption ``c`` sweeping lanes about ``ρ`` apart
covers each point for about ``2ρ / L`` of its lap (``L`` its path length), and a region of
area ``A`` needs ``L ≈ A / ρ``. Its margin at a point is then about ``2 c ρ² / A − p``, so the
production-weighted area a robot can keep stable grows as ``c ρ²``: that is the robot's
*capacity*. :func:`balanced_partition` is a weighted k-means whose assignment step adds a
per-robot offset (a price) that it adjusts until every part's production load is
proportional to its robot's capacity.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["balanced_partition", "capacity"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def capacity(consumption: ArrayLike, footprint: ArrayLike) -> FloatArray:
    """``c ρ²`` per robot (module docstring), normalised to sum to 1.

    Examples
    --------
    >>> capacity([1.0, 1.0], [1.0, 2.0]).tolist()
    [0.2, 0.8]
    """
    w = np.asarray(consumption, dtype=np.float64) * np.asarray(footprint, dtype=np.float64) ** 2
    return np.asarray(w / w.sum(), dtype=np.float64)


def balanced_partition(
    xy: ArrayLike,
    load: ArrayLike,
    shares: ArrayLike,
    *,
    seed: int = 0,
    iterations: int = 200,
) -> IntArray:
    """Assign each point to a part so that part ``k`` holds about ``shares[k]`` of the load.

    Parameters
    ----------
    xy : array_like, shape (N, 2)
        Points (m).
    load : array_like, shape (N,)
        Weight of each point (its production, plus a small floor so empty regions still
        count as area to sweep).
    shares : array_like, shape (K,)
        Target share of the total load per part (sums to 1).
    seed : int
        Seed of the k-means++ start.
    iterations : int
        Lloyd steps; each also moves the prices towards balance.

    Returns
    -------
    ndarray of int, shape (N,)
        The part of each point, every part non-empty when ``N >= K``.
    """
    X = np.asarray(xy, dtype=np.float64)
    w = np.asarray(load, dtype=np.float64)
    target = np.asarray(shares, dtype=np.float64) * float(w.sum())
    K = target.size
    rng = np.random.default_rng(seed)
    # k-means++ seeding, weighted by load.
    centres = [X[rng.choice(X.shape[0], p=w / w.sum())]]
    for _ in range(1, K):
        d2 = np.min([np.sum((X - c) ** 2, axis=1) for c in centres], axis=0) * w
        centres.append(X[rng.choice(X.shape[0], p=d2 / d2.sum())] if d2.sum() > 0 else X[0])
    C = np.array(centres)
    price = np.zeros(K)
    part = np.zeros(X.shape[0], dtype=np.intp)
    best, best_dev = part, np.inf
    for it in range(iterations):
        d2 = np.sum((X[:, None, :] - C[None, :, :]) ** 2, axis=2)
        part = np.argmin(d2 + price[None, :], axis=1).astype(np.intp)
        got = np.bincount(part, weights=w, minlength=K)
        dev = float(np.max(np.abs(got / target - 1.0)))
        if dev < best_dev:
            best, best_dev = part.copy(), dev
        # A power diagram: raise the offset of an overloaded part, lower an underloaded
        # one, in units of the typical squared distance, with a decaying step.
        unit = float(np.median(np.min(d2, axis=1))) + 1e-12
        price += 4.0 * unit / (1.0 + 0.05 * it) * np.clip(got / target - 1.0, -1.0, 1.0)
        price -= price.mean()
        for k in range(K):
            m = part == k
            if m.any():
                C[k] = np.average(X[m], axis=0, weights=w[m])
    part = best
    for k in range(K):  # never an empty part: give it the nearest point of the largest one
        if not np.any(part == k):
            big = int(np.argmax(np.bincount(part, minlength=K)))
            idx = np.flatnonzero(part == big)
            part[idx[np.argmin(np.sum((X[idx] - C[k]) ** 2, axis=1))]] = k
    return part
