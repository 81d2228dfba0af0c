r"""The maximum-stability-margin LP for any number of robots (theory §4.1).

One Charnes–Cooper change of variables per robot, ``y_r = α_r / T_r`` and ``t_r = 1/T_r``, makes
the ratio ``τ_r / T_r`` linear. Each robot keeps its own period: no common or fixed period and no
communication at run time.

.. math::

    \max_{y, t, B} \; B \quad \text{s.t.} \quad
    \sum_r c_r(q) \sum_j Φ_{rj}(q)\, y_{rj} - B \ge p(q) \;\; \forall q, \qquad
    \sum_j Λ_{rj}\, y_{rj} = 1 \;\; \forall r,

    y_{rj} - t_r / v_{\max,rj} \ge 0, \qquad y_{rj} - t_r / v_{\min,rj} \le 0, \qquad
    y \ge 0,\; t \ge 0,\; B \text{ free.}

The period variable ``t_r`` appears only in the two box rows per cell, so the point rows stay as
sparse as ``Φ``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import Csr, hstack
from persimon.controllers._basis import Basis
from persimon.controllers._highs import LinearProgram, SolverTolerances, Status, first_rows
from persimon.controllers._stages import Layout, Program, solve_stage

if TYPE_CHECKING:
    from persimon._sparse import SparseLike

__all__ = ["MarginProgram", "MarginResult", "dedupe_rows", "margin_program", "solve_margin_lp"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Above this many distinct point rows the LP is solved by row generation.
ROW_GENERATION_THRESHOLD = 2_000


@dataclass(frozen=True, eq=False)
class MarginResult:
    """Raw LP outcome: per-robot coefficients ``α_r`` and periods, and ``B*``."""

    status: Status
    message: str
    coefficients: tuple[FloatArray, ...]
    periods: FloatArray
    margin: float
    rows_used: int
    rows_total: int
    rounds: int
    iterations: int
    seconds: float
    tolerances: SolverTolerances | None = None
    row_tolerance: float = 0.0


def _projection_weights(n_cols: int) -> FloatArray:
    """A fixed generic direction for :func:`dedupe_rows`: ``w_j = (frac(j φ) − ½)(frac(j (√2 −
    1)) + ½)``, the product of two Weyl sequences. Equal rows project equally whatever the
    direction (and neighbours with equal keys are compared exactly), but a direction linear
    in ``j`` (one Weyl sequence) gives every row of one shape shifted along the columns — the
    prefix-time rows, ``c (e_b − e_a)`` — the same projection up to rounding: such rows
    collided and sorted between copies, which then stayed apart. The product is not
    translation-invariant. One direction, not two: a product with a vector costs half of one
    with two columns (1.2 against 2.3 ms on 130,000 entries). No random generator (whose
    first use imports ``numpy.random``, ~14 ms of a process's start)."""
    j = np.arange(1, n_cols + 1, dtype=np.float64)
    w: FloatArray = (np.mod(j * 0.6180339887498949, 1.0) - 0.5) * (
        np.mod(j * 0.41421356237309503, 1.0) + 0.5)
    return w


def dedupe_rows(G: Csr | SparseLike, p: FloatArray) -> tuple[Csr, FloatArray, IntArray]:
    """Merge points whose rows ``c Φ`` are identical, keeping the largest ``p`` (it dominates).

    Fully covered and barely touched points often share rows exactly. Rows are sorted by a
    fixed generic projection and the number of non-zeros; identical rows give bitwise-identical
    projections (same indices, same data, same summation order), so they end up next to each
    other. Neighbours with the same key are then compared entry by entry, and only rows that
    are exactly equal are merged: distinct rows whose projections happen to coincide stay
    apart (a merge of distinct rows would drop a constraint).

    Returns the distinct rows, their ``p``, and the group of every original row.
    """
    G = Csr.of(G)
    proj = G @ _projection_weights(G.shape[1])
    nnz = np.diff(G.indptr).astype(np.float64)
    order = np.lexsort((nnz, proj))
    key = np.column_stack((proj, nnz))[order]
    new = np.ones(order.size, dtype=bool)
    new[1:] = np.any(key[1:] != key[:-1], axis=1)
    same = np.flatnonzero(~new)  # row order[i] has the key of order[i - 1]
    if same.size:
        a, b = G.take_rows(order[same]), G.take_rows(order[same - 1])
        # Equal non-zero counts (part of the key): the entries of each pair line up.
        differs = (a.indices != b.indices) | (a.data != b.data)
        new[same[np.bincount(a.row_ids()[differs], minlength=same.size) > 0]] = True
    inverse = np.empty(order.size, dtype=np.intp)
    inverse[order] = np.cumsum(new) - 1
    first = order[new]
    if first.size == G.shape[0]:  # nothing to merge: keep G as it is (no copy)
        return G, np.asarray(p, dtype=np.float64), np.arange(G.shape[0])
    # Renumber groups in the order of their first row (memory-friendly row gathering).
    perm = np.argsort(first)
    rank = np.empty(first.size, dtype=np.intp)
    rank[perm] = np.arange(first.size)
    inverse = rank[inverse]
    first = first[perm]
    p_group = np.full(first.size, -np.inf)
    np.maximum.at(p_group, inverse, p)
    return G.take_rows(first), p_group, inverse


def _fixed_rows(
    bases: list[Basis], offsets: list[int], n_y: int, waiting: FloatArray
) -> tuple[Csr, FloatArray, FloatArray]:
    """``Σ Λ y + Δ t = 1`` per robot and the two box rows per coefficient."""
    n = len(bases)
    n_col = n_y + n + 1
    rows: list[NDArray[np.generic]] = []
    cols: list[NDArray[np.generic]] = []
    vals: list[NDArray[np.generic]] = []
    lo: list[NDArray[np.generic]] = []
    hi: list[NDArray[np.generic]] = []
    r0 = 0
    for r, (b, off) in enumerate(zip(bases, offsets, strict=True)):
        J = b.size
        # With waiting Δ_r per lap the lap lasts T_r + Δ_r and t_r = 1/(T_r + Δ_r).
        rows.append(np.full(J + 1, r0))
        cols.append(np.append(off + np.arange(J), n_y + r))
        vals.append(np.append(b.Lambda, waiting[r]))
        lo.append(np.ones(1))
        hi.append(np.ones(1))
        r0 += 1
        # y_j - t/v_max >= 0
        idx = r0 + np.arange(J)
        rows += [idx, idx]
        cols += [off + np.arange(J), np.full(J, n_y + r)]
        vals += [np.ones(J), -b.lower]
        lo.append(np.zeros(J))
        hi.append(np.full(J, np.inf))
        r0 += J
        # y_j - t/v_min <= 0 where v_min > 0
        fin = np.flatnonzero(np.isfinite(b.upper))
        idx = r0 + np.arange(fin.size)
        rows += [idx, idx]
        cols += [off + fin, np.full(fin.size, n_y + r)]
        vals += [np.ones(fin.size), -b.upper[fin]]
        lo.append(np.full(fin.size, -np.inf))
        hi.append(np.zeros(fin.size))
        r0 += fin.size
    A = Csr.from_coo(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals),
                     (r0, n_col)).eliminate_zeros()  # a zero waiting time adds no coefficient
    return (
        A,
        np.concatenate([np.asarray(x, dtype=float) for x in lo]),
        np.concatenate([np.asarray(x, dtype=float) for x in hi]),
    )


def _point_rows(G: Csr, n_extra: int) -> Csr:
    """Point rows ``G y − B`` padded with the ``t`` columns."""
    k = G.shape[0]
    minus_b = Csr.from_coo(np.arange(k), np.zeros(k, dtype=np.intp), -np.ones(k), (k, 1))
    return hstack([G, Csr.empty(k, n_extra - 1), minus_b])


@dataclass(frozen=True, eq=False)
class MarginProgram:
    """The margin LP as a stage :class:`Program`, its :class:`Layout` and column offsets."""

    program: Program
    layout: Layout
    offsets: IntArray
    n_distinct: int

    def recover(
        self, x: FloatArray, bases: list[Basis]
    ) -> tuple[tuple[FloatArray, ...], FloatArray]:
        """``α_r = clip(y_r / t_r)`` and ``T_r = Λ_r α_r`` from a solution ``x``."""
        n_y = int(self.offsets[-1])
        coefs = []
        periods = np.empty(len(bases))
        for r, b in enumerate(bases):
            t_r = float(x[n_y + r])
            y_r = x[self.offsets[r] : self.offsets[r + 1]]
            # Tiny solver noise can put α a hair outside its box; the box is the speed limit.
            alpha = np.clip(y_r / t_r, b.lower, b.upper)
            coefs.append(alpha)
            periods[r] = float(b.Lambda @ alpha)
        return tuple(coefs), periods


def margin_program(
    G: Csr | SparseLike,
    p: FloatArray,
    bases: list[Basis],
    *,
    row_generation: bool | None = None,
    tolerance: float = 1e-9,
    initial_rows: int = 250,
    waiting: FloatArray | None = None,
) -> MarginProgram:
    """Build §4.1 for point rows ``G`` and productions ``p`` (see :func:`solve_margin_lp`).

    Columns ``[y_1 .. y_n, t_1 .. t_n, B]``; the cost minimises ``−B``.
    """
    n = len(bases)
    offsets = np.concatenate(([0], np.cumsum([b.size for b in bases]))).astype(np.intp)
    n_y = int(offsets[-1])
    n_col = n_y + n + 1
    Gd, pd, _ = dedupe_rows(G, np.asarray(p, dtype=np.float64))
    N = Gd.shape[0]
    scale = max(
        float(np.max(np.abs(pd), initial=0.0)), float(np.max(np.abs(Gd.data), initial=0.0)), 1e-300
    )
    tol = tolerance * scale
    if row_generation is None:
        row_generation = N > ROW_GENERATION_THRESHOLD

    wait = np.zeros(n) if waiting is None else np.asarray(waiting, dtype=np.float64)
    A_fix, lo_fix, hi_fix = _fixed_rows(bases, list(offsets[:-1]), n_y, wait)
    cost = np.zeros(n_col)
    cost[-1] = -1.0  # maximise B
    col_lo = np.zeros(n_col)
    col_lo[-1] = -np.inf
    col_hi = np.full(n_col, np.inf)

    initial = None
    if row_generation and initial_rows < N:
        # Start from a stratified sample plus the worst points at v = v_max everywhere.
        y_ref = np.concatenate([b.lower / float(b.Lambda @ b.lower) for b in bases])
        ref_slack = Gd @ y_ref - pd
        initial = first_rows(ref_slack, initial_rows)

    def rows(idx: IntArray) -> tuple[Csr, FloatArray, FloatArray]:
        return _point_rows(Gd.take_rows(idx), n + 1), pd[idx], np.full(idx.size, np.inf)

    def violation(x: FloatArray) -> FloatArray:
        return np.asarray(pd + x[n_col - 1] - Gd @ x[:n_y], dtype=np.float64)

    fixed = LinearProgram(cost, col_lo, col_hi, A_fix, lo_fix, hi_fix)
    program = Program(fixed, N, rows, violation, n_col, initial, tol, initial_rows)
    return MarginProgram(program, margin_layout(bases, offsets, n_col), offsets, N)


def margin_layout(bases: list[Basis], offsets: IntArray, n_col: int) -> Layout:
    """The stages' :class:`Layout` of a margin program whose first columns are
    ``[y_1 .. y_n, t_1 .. t_n]`` (``offsets``: each robot's ``y``) out of ``n_col``."""
    n = len(bases)
    n_y = int(offsets[-1])
    rate = np.zeros(n_col)
    rate[n_y : n_y + n] = -1.0  # maximise Σ t_r = Σ 1/(T_r + Δ_r)
    # A-priori scales for the tie-break: Λ y = 1 makes y ~ 1/L, and t ~ 1/T_min.
    shape = np.arange(n_y + n)
    shape_scale = np.concatenate(
        [np.full(b.size, 1.0 / b.length) for b in bases]
        + [np.array([1.0 / float(b.Lambda @ b.lower) for b in bases])]
    )
    return Layout(
        tuple(np.arange(offsets[r], offsets[r + 1]) for r in range(n)),
        rate,
        shape,
        shape_scale,
        float(sum(1.0 / float(b.Lambda @ b.lower) for b in bases)),
    )


def solve_margin_lp(
    G: Csr | SparseLike,
    p: FloatArray,
    bases: list[Basis],
    *,
    row_generation: bool | None = None,
    tolerance: float = 1e-9,
    initial_rows: int = 250,
    max_rounds: int = 200,
    waiting: FloatArray | None = None,
) -> MarginResult:
    """Solve §4.1 for point rows ``G = [c_1 Φ_1, ..., c_n Φ_n]`` (N, Σ J_r) and productions ``p``.

    ``row_generation`` (default: automatic above :data:`ROW_GENERATION_THRESHOLD` distinct
    rows) solves on a subset of points, computes every point's slack with one sparse mat-vec,
    adds the most violated rows and warm-starts the dual simplex, until no point is violated
    by more than ``tolerance`` times the scale of ``p`` and ``c``.

    ``waiting`` (n,) is a worst-case stop time per lap ``Δ_r`` (s) for each robot (collision
    avoidance, theory §5): the normalisation row becomes ``Σ_j Λ_rj y_rj + Δ_r t_r = 1``, so
    ``B*`` is the margin guaranteed when every lap lasts up to ``T_r + Δ_r``.
    """
    t0 = time.perf_counter()
    mp = margin_program(
        G,
        p,
        bases,
        row_generation=row_generation,
        tolerance=tolerance,
        initial_rows=initial_rows,
        waiting=waiting,
    )
    o = solve_stage("margin", mp.program, sense=-1.0)
    n = len(bases)
    seconds = time.perf_counter() - t0
    if o.status is not Status.OPTIMAL:
        empty = tuple(np.zeros(0) for _ in bases)
        return MarginResult(
            o.status,
            o.message,
            empty,
            np.full(n, np.nan),
            float("nan"),
            o.active.size,
            mp.n_distinct,
            o.rounds,
            o.iterations,
            seconds,
            o.tolerances,
            o.row_tolerance,
        )
    coefs, periods = mp.recover(o.x, bases)
    return MarginResult(
        Status.OPTIMAL,
        o.message,
        coefs,
        periods,
        o.value,
        o.active.size,
        mp.n_distinct,
        o.rounds,
        o.iterations,
        seconds,
        o.tolerances,
        o.row_tolerance,
    )
