"""Laps per common period for synchronised plans (theory §12, "Laps per period").

Robot ``r`` doing ``m_r`` laps per period ``T`` needs ``T`` in
``[m_r T_min,r, m_r T_max,r]`` with ``T_min,r = Σ λ / v_max`` and ``T_max,r = Σ λ / v_min``
(``inf`` where some ``v_min = 0``). A common period exists iff these ranges intersect.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from persimon.controllers._problem import ControlProblem
from persimon.errors import InfeasibleError, InputError

__all__ = ["MAX_AUTO_LAPS", "choose_laps", "lap_time_ranges"]

#: Largest number of laps per period the automatic choice tries.
MAX_AUTO_LAPS = 6
#: Spread of full-speed period multiples accepted without looking for more laps.
SPREAD_OK = 1.5
#: Largest number of candidate lap vectors enumerated by the automatic choice.
_MAX_CANDIDATES = 500_000


def lap_time_ranges(problem: ControlProblem) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(T_min, T_max)`` per robot (s): lap time at ``v_max`` and at ``v_min`` everywhere."""
    lo, hi = [], []
    for r in problem.robots:
        lam = np.diff(r.limit_breakpoints)
        lo.append(float(lam @ (1.0 / r.v_max)))
        hi.append(math.inf if np.any(r.v_min <= 0) else float(lam @ (1.0 / r.v_min)))
    return np.array(lo), np.array(hi)


def _no_common_period(problem: ControlProblem, laps: Sequence[int], given: bool) -> InfeasibleError:
    lo, hi = lap_time_ranges(problem)
    m = np.asarray(laps, dtype=np.float64)
    a, b = int(np.argmax(m * lo)), int(np.argmin(m * hi))
    ra, rb = problem.robots[a], problem.robots[b]
    how = "robots[].laps_per_period" if given else f"any laps per period up to {MAX_AUTO_LAPS}"
    msg = (
        f"no common period fits the speed limits with {how}: robots[{ra.index}] ({ra.name}) "
        f"doing {laps[a]} lap(s) needs T >= {m[a] * lo[a]:.6g} s but robots[{rb.index}] "
        f"({rb.name}) doing {laps[b]} lap(s) needs T <= {m[b] * hi[b]:.6g} s; set "
        f"robots[].laps_per_period, widen the speed limits, or use --schedule independent"
    )
    return InfeasibleError(msg)


def choose_laps(
    problem: ControlProblem, given: Sequence[int | None] | None = None
) -> tuple[int, ...]:
    """Laps per period of every robot: ``given`` where set, else chosen (theory §12).

    Automatic choice, over ``1 <= m_r <= MAX_AUTO_LAPS`` with greatest common divisor 1 and
    intersecting period ranges: the spread ``σ = max m_r T_min,r / min m_r T_min,r`` (how much
    the fastest robot must slow down) is first reduced to :data:`SPREAD_OK`, then the fewest
    laps ``max m_r``, then the smallest ``σ``, then ``Σ m_r``.

    Raises
    ------
    InputError
        A given value is not an integer >= 1.
    InfeasibleError
        No common period fits the speed limits (names the two robots whose ranges miss).

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> from persimon.controllers._problem import RobotProblem
    >>> def ring(L):
    ...     arcs = NS(length=L, n_points=1, indptr=[0, 1], start=[0.0], end=[1.0])
    ...     return RobotProblem.constant_limits("r%g" % L, arcs, [1.0], 0.1, 1.0)
    >>> choose_laps(ControlProblem([0.1], (ring(10.0), ring(20.0))))   # 2 × 10 s = 1 × 20 s
    (2, 1)
    """
    n = len(problem.robots)
    fixed: list[int | None] = [None] * n if given is None else list(given)
    for r, g in zip(problem.robots, fixed, strict=True):
        if g is not None and (isinstance(g, bool) or int(g) != g or int(g) < 1):
            msg = f"robots[{r.index}].laps_per_period must be an integer >= 1 (got {g!r})"
            raise InputError(msg)
    lo, hi = lap_time_ranges(problem)
    free = [k for k in range(n) if fixed[k] is None]
    if not free:
        laps = tuple(int(v) for v in fixed if v is not None)
        if np.max(np.multiply(laps, lo)) > np.min(np.multiply(laps, hi)) * (1 + 1e-12):
            raise _no_common_period(problem, laps, True)
        return laps
    ranked = _ranked(problem, fixed, free, lo, hi)
    if not ranked:
        raise _no_common_period(problem, [1 if v is None else int(v) for v in fixed], False)
    return ranked[0]


def lap_candidates(
    problem: ControlProblem, given: Sequence[int | None] | None, count: int
) -> list[tuple[int, ...]]:
    """The first ``count`` lap vectors in the order of :func:`choose_laps` (one if all given)."""
    first = choose_laps(problem, given)
    n = len(problem.robots)
    fixed: list[int | None] = [None] * n if given is None else list(given)
    free = [k for k in range(n) if fixed[k] is None]
    if not free:
        return [first]
    lo, hi = lap_time_ranges(problem)
    return _ranked(problem, fixed, free, lo, hi)[:count]


def _ranked(
    problem: ControlProblem, fixed: list[int | None], free: list[int],
    lo: NDArray[np.float64], hi: NDArray[np.float64],
) -> list[tuple[int, ...]]:
    n = len(problem.robots)
    top = MAX_AUTO_LAPS
    while top > 1 and top ** len(free) > _MAX_CANDIDATES:
        top -= 1
    keyed: list[tuple[tuple[float, int, float, int, tuple[int, ...]], tuple[int, ...]]] = []
    for combo in itertools.product(range(1, top + 1), repeat=len(free)):
        vec = [0 if v is None else int(v) for v in fixed]
        for k, v in zip(free, combo, strict=True):
            vec[k] = v
        laps = tuple(vec)
        if math.gcd(*laps) != 1 and len(free) == n:
            continue
        a = np.multiply(laps, lo)
        if np.max(a) > np.min(np.multiply(laps, hi)) * (1 + 1e-12):
            continue
        spread = float(np.max(a) / np.min(a))
        # Fewest laps among the plans where no robot must slow below 1/SPREAD_OK of its
        # full-speed lap rate; past that, the smallest spread.
        keyed.append(((max(spread, SPREAD_OK), max(laps), spread, sum(laps), laps), laps))
    keyed.sort()
    return [laps for _, laps in keyed]
