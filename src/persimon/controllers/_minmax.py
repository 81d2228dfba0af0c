r"""Minimum steady-state peak field for ONE robot, with exact window rows (theory §4.2).

For a point ``q`` covered by arcs ``I_1..I_m`` (cyclic order by start), the steady-state field
just before the footprint enters ``I_{k+1}`` is, by the Lindley (reflected-walk) formula,

.. math::  Z = \max_{u} \int_u^{t} (p - c\,1_{\text{covered}}) \,dt' ,

the largest net production over windows ending at that entry. Between events the integrand is
constant, so the maximising ``u`` is where the rate switches from ``p − c < 0`` to ``p``, i.e. the
END of an arc ``I_s``; windows longer than one lap only add the non-positive net change per lap
``pT − cτ``. The peak over a lap is the maximum over entries (the field only rises in gaps), so

.. math::  \bar Z(q) = \max_{s, k}\; p\, t(e_s \to a_{k+1}) - c \sum_{i=s+1}^{k} t(I_i)

over the ``m²`` cyclic pairs ``(s, k)``, ``k = s..s+m−1`` (``s = k`` is the gap after ``I_k``;
for ``m = 1`` the single row is ``p(T − τ)``). Each travel time is linear in the slowness
coefficients ``α``, so with ``T = Σ_j Λ_j α_j`` as an explicit variable:

.. math::

    \min_{α, T, \bar Z} \bar Z \quad\text{s.t.}\quad
    \text{window}_{q,s,k}(α, T) \le \bar Z, \quad
    c\,Φ(q)\,α - (p(q) + δ)\, T \ge 0, \quad
    T = Λ α, \quad 1/v_{\max} \le α \le 1/v_{\min}.

A window stretch longer than half the loop is written as ``T`` minus its complement so that
every row stays sparse.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import Csr, as_scipy
from persimon.controllers._basis import Basis
from persimon.controllers._highs import LinearProgram, SolverTolerances, Status, first_rows
from persimon.controllers._problem import RobotProblem
from persimon.controllers._stages import Layout, Program, solve_stage

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = [
    "MinmaxProgram",
    "MinmaxResult",
    "minmax_program",
    "solve_minmax_lp",
    "window_rows",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Above this many candidate rows the LP is solved by row generation.
ROW_GENERATION_THRESHOLD = 2_000


@dataclass(frozen=True, eq=False)
class MinmaxResult:
    """Raw LP outcome: coefficients ``α``, period and the optimal peak ``Z̄*``."""

    status: Status
    message: str
    coefficients: tuple[FloatArray, ...]
    period: float
    peak: float
    rows: int
    iterations: int
    seconds: float
    rounds: int = 1
    rows_total: int = 0
    tolerances: SolverTolerances | None = None
    row_tolerance: float = 0.0


def window_rows(
    robot: RobotProblem, basis: Basis, production: FloatArray, points: IntArray
) -> tuple[sps.csr_array, FloatArray, IntArray]:
    """All ``m²`` window rows of the given points: ``(W (R, J), coefficient of T (R,), owner)``.

    Row ``w`` of ``W α + t_w T`` is the net production over window ``w`` (field units).
    """
    arcs = robot.arcs
    L = robot.length
    indptr = np.asarray(arcs.indptr, dtype=np.intp)
    a = np.asarray(arcs.start, dtype=np.float64)
    e = np.asarray(arcs.end, dtype=np.float64)
    pts = np.asarray(points, dtype=np.intp)
    m = np.diff(indptr)[pts]
    pts, m = pts[m > 0], m[m > 0]
    J = basis.size
    if pts.size == 0:
        return sps.csr_array((0, J)), np.zeros(0), np.zeros(0, dtype=np.intp)
    n_pairs = m * m
    owner_local = np.repeat(np.arange(pts.size), n_pairs)
    q = pts[owner_local]
    mm = m[owner_local]
    first = indptr[q]
    loc = np.arange(int(n_pairs.sum())) - np.repeat(np.cumsum(n_pairs) - n_pairs, n_pairs)
    s_idx = loc // mm
    o = loc % mm  # k = s + o
    nxt = s_idx + o + 1
    win_lo = e[first + s_idx]
    win_hi = a[first + nxt % mm] + L * (nxt >= mm)
    p = production[q]
    c = robot.consumption[q]
    long = (win_hi - win_lo) > 0.5 * L
    lo = np.where(long, win_hi, win_lo)
    hi = np.where(long, win_lo + L, win_hi)
    stretch = as_scipy(basis.integrate(lo, hi))
    sign = np.where(long, -p, p)
    W = sps.csr_array(sps.diags_array(sign) @ stretch)
    t_coef = np.where(long, p, 0.0)
    # Arcs strictly inside the window: I_{s+1} .. I_{s+o}.
    n_in = o
    row_of = np.repeat(np.arange(q.size), n_in)
    inner = np.arange(int(n_in.sum())) - np.repeat(np.cumsum(n_in) - n_in, n_in) + 1
    arc_idx = first[row_of] + (s_idx[row_of] + inner) % mm[row_of]
    if arc_idx.size:
        uniq, inv = np.unique(arc_idx, return_inverse=True)
        arc_int = as_scipy(basis.integrate(a[uniq], e[uniq]))
        S = sps.csr_array((c[row_of], (row_of, inv.ravel())), shape=(q.size, uniq.size))
        W = sps.csr_array(W - S @ arc_int)
    return W, t_coef, q


@dataclass(frozen=True, eq=False)
class MinmaxProgram:
    """The §4.2 LP as a stage :class:`Program` (columns ``[α (J), T, Z̄]``) and its layout."""

    program: Program
    layout: Layout
    n_candidates: int


def minmax_program(
    robot: RobotProblem,
    basis: Basis,
    phi: Csr | sps.csr_array,
    production: FloatArray,
    counted: NDArray[np.bool_],
    min_margin: float,
    *,
    row_generation: bool | None = None,
    tolerance: float = 1e-9,
    initial_rows: int = 250,
) -> MinmaxProgram:
    """Build §4.2 (see :func:`solve_minmax_lp`); the cost minimises ``Z̄``."""
    J = basis.size
    iZ = J + 1
    n_col = J + 2
    pts = np.flatnonzero(counted & (production > 0))
    W, t_coef, _ = window_rows(robot, basis, production, pts)
    R = W.shape[0]
    win = sps.hstack(
        [W, sps.csr_array(t_coef[:, None]), sps.csr_array(-np.ones((R, 1)))], format="csr"
    )
    stab_pts = np.flatnonzero(counted & (production + min_margin > 0))
    k = stab_pts.size
    cphi = sps.csr_array(sps.diags_array(robot.consumption[stab_pts]) @ as_scipy(phi)[stab_pts])
    stab = sps.hstack(
        [cphi, sps.csr_array(-(production[stab_pts] + min_margin)[:, None]), sps.csr_array((k, 1))],
        format="csr",
    )
    period = sps.csr_array(np.concatenate((-basis.Lambda, [1.0, 0.0]))[None, :])
    C = sps.csr_array(sps.vstack([stab, win], format="csr"))
    lo = np.concatenate((np.zeros(k), np.full(R, -np.inf)))
    hi = np.concatenate((np.full(k, np.inf), np.zeros(R)))
    cost = np.zeros(n_col)
    cost[iZ] = 1.0
    col_lo = np.concatenate((basis.lower, [0.0, 0.0]))
    col_hi = np.concatenate((basis.upper, [np.inf, np.inf]))
    fixed = LinearProgram(cost, col_lo, col_hi, period, np.zeros(1), np.zeros(1))
    n_cand = C.shape[0]
    if row_generation is None:
        row_generation = n_cand > ROW_GENERATION_THRESHOLD
    initial = None
    if row_generation and n_cand > initial_rows:
        # Start from the rows that bind hardest at v = v_max everywhere, plus a sample.
        x_ref = np.concatenate((basis.lower, [float(basis.Lambda @ basis.lower), 0.0]))
        v_ref = _violation(C, lo, hi, x_ref)
        initial = first_rows(-v_ref, initial_rows)
    scale = max(float(np.max(production, initial=0.0)), float(np.max(robot.consumption)))
    program = Program(
        fixed,
        n_cand,
        lambda idx: (sps.csr_array(C[idx]), lo[idx], hi[idx]),
        lambda x: _violation(C, lo, hi, x),
        n_col,
        initial,
        # Rows are in field units (rates × seconds): scale by the shortest possible period.
        tolerance * scale * max(1.0, float(basis.Lambda @ basis.lower)),
        initial_rows,
    )
    rate = np.zeros(n_col)
    rate[J] = 1.0  # the shortest period: the most laps per hour
    layout = Layout(
        (np.arange(J),),
        rate,
        np.arange(J),
        np.asarray(basis.lower, dtype=float),
        float(basis.Lambda @ basis.lower),
    )
    return MinmaxProgram(program, layout, n_cand)


def solve_minmax_lp(
    robot: RobotProblem,
    basis: Basis,
    phi: Csr | sps.csr_array,
    production: FloatArray,
    counted: NDArray[np.bool_],
    min_margin: float,
    *,
    row_generation: bool | None = None,
    tolerance: float = 1e-9,
    initial_rows: int = 250,
) -> MinmaxResult:
    """Build and solve the §4.2 LP (variables ``α (J)``, ``T``, ``Z̄``).

    Window and stability rows are candidates for row generation (automatic above
    :data:`ROW_GENERATION_THRESHOLD` rows), as for the margin LP.
    """
    t0 = time.perf_counter()
    mp = minmax_program(
        robot,
        basis,
        phi,
        production,
        counted,
        min_margin,
        row_generation=row_generation,
        tolerance=tolerance,
        initial_rows=initial_rows,
    )
    o = solve_stage("minmax", mp.program)
    seconds = time.perf_counter() - t0
    if o.status is not Status.OPTIMAL:
        return MinmaxResult(
            o.status,
            o.message,
            (np.zeros(0),),
            float("nan"),
            float("nan"),
            o.active.size,
            o.iterations,
            seconds,
            o.rounds,
            mp.n_candidates,
            o.tolerances,
            o.row_tolerance,
        )
    alpha = np.clip(o.x[: basis.size], basis.lower, basis.upper)
    return MinmaxResult(
        Status.OPTIMAL,
        o.message,
        (alpha,),
        float(basis.Lambda @ alpha),
        o.value,
        o.active.size,
        o.iterations,
        seconds,
        o.rounds,
        mp.n_candidates,
        o.tolerances,
        o.row_tolerance,
    )


def _violation(C: sps.csr_array, lo: FloatArray, hi: FloatArray, x: FloatArray) -> FloatArray:
    v = C @ x
    return np.asarray(np.maximum(lo - v, v - hi), dtype=np.float64)
