"""Variable lower bound rows as column bounds (``_shift.BoundShift``): the same LP."""

from __future__ import annotations

import numpy as np
import pytest

from persimon._sparse import Csr
from persimon.controllers._highs import LinearProgram, RowGeneration, Status
from persimon.controllers._shift import BoundShift

INF = np.inf


def _lp(rows: list[dict[int, float]], lower: list[float], upper: list[float], n_col: int,
        col_upper: dict[int, float] | None = None) -> LinearProgram:
    r = [i for i, row in enumerate(rows) for _ in row]
    c = [j for row in rows for j in row]
    v = [a for row in rows for a in row.values()]
    col_hi = np.full(n_col, INF)
    for j, u in (col_upper or {}).items():
        col_hi[j] = u
    return LinearProgram(np.zeros(n_col), np.zeros(n_col), col_hi,
                         Csr.from_coo(r, c, v, (len(rows), n_col)),
                         np.array(lower, dtype=float), np.array(upper, dtype=float))


def test_find_takes_exactly_the_variable_lower_bound_rows() -> None:
    # Columns: t, y0, y1, y2, y3, y4, s (every lower bound 0; y4 <= 7).
    t, y0, y1, y2, y3, y4, s = range(7)
    rows = [
        {t: -0.5, y0: 1.0},  # 0: y0 >= 0.5 t (the -l entry first in the row): shifted
        {y1: 1.0, s: -2.0},  # 1: y1 >= 2 s, but s is shifted itself (row 6): no chains
        {t: -1.0, y2: 2.0},  # 2: 2 y2 >= t: not a +1 on y2, stays a row
        {t: -1.0, y3: 1.0},  # 3: has an upper bound (below), stays a row
        {t: -3.0, y0: 1.0},  # 4: y0's second lower bound: the first one shifts y0
        {y1: 1.0, y2: 1.0},  # 5: an ordinary row
        {t: -1.5, s: 1.0},  # 6: s >= 1.5 t: shifted (so row 1 stays)
        {t: -1.0, y4: 1.0},  # 7: y4 has a finite upper bound: stays a row
    ]
    lower = [0.0] * 8
    upper = [INF, INF, INF, 5.0, INF, 4.0, INF, INF]
    upper[5], lower[5] = 4.0, -INF
    sh = BoundShift.find(_lp(rows, lower, upper, 7, {y4: 7.0}))
    assert sh is not None
    assert sh.cols.tolist() == [y0, s]
    assert sh.by.tolist() == [t, t]
    assert sh.coef.tolist() == [0.5, 1.5]
    assert sh.dropped.tolist() == [0, 6]


def test_find_reads_the_plus_one_entry_first_or_last() -> None:
    # y1 >= 2 s with y1 before s in the row (column order), and the reverse.
    sh = BoundShift.find(_lp([{0: 1.0, 1: -2.0}, {2: -4.0, 3: 1.0}], [0.0, 0.0], [INF, INF], 4))
    assert sh is not None
    assert sh.cols.tolist() == [0, 3]
    assert sh.by.tolist() == [1, 2]
    assert sh.coef.tolist() == [2.0, 4.0]


def test_find_returns_none_without_such_rows() -> None:
    assert BoundShift.find(_lp([{0: 1.0, 1: 1.0}], [1.0], [INF], 2)) is None
    assert BoundShift.find(_lp([], [], [], 3)) is None


def test_rows_cost_and_solution_are_the_change_of_variables() -> None:
    # y = M z with M = I + Σ coef_j e_j e_by_j^T: rows A -> A M, cost c -> M^T c.
    rng = np.random.default_rng(3)
    n = 9
    sh = BoundShift(np.array([1, 4, 5]), np.array([0, 0, 8]), np.array([0.25, 1.5, 3.0]),
                    np.zeros(0, dtype=np.intp))
    M = np.eye(n)
    M[sh.cols, sh.by] = sh.coef
    A = rng.normal(size=(6, n)) * (rng.random((6, n)) < 0.5)
    got = sh.rows(Csr.from_coo(*np.nonzero(A), A[np.nonzero(A)], A.shape)).toarray()
    np.testing.assert_allclose(got, A @ M, rtol=1e-15, atol=0)
    c = rng.normal(size=n)
    np.testing.assert_allclose(sh.cost(c), M.T @ c, rtol=1e-15, atol=0)
    z = rng.random(n)
    np.testing.assert_allclose(sh.solution(z), M @ z, rtol=1e-15, atol=0)


def test_rows_drop_coefficients_that_cancel_exactly() -> None:
    # y1 - y0 with both shifted by t at the same coef: the t entries cancel to 0 (dropped).
    sh = BoundShift(np.array([0, 1]), np.array([2, 2]), np.array([0.2, 0.2]),
                    np.zeros(0, dtype=np.intp))
    out = sh.rows(Csr.from_coo([0, 0], [0, 1], [-1.0, 1.0], (1, 3)))
    assert out.indices.tolist() == [0, 1]


def _margin_like(seed: int, n_groups: int, cells: int, n_points: int):  # type: ignore[no-untyped-def]
    """max B s.t. Λ_r·y_r = 1, l t_r <= y_r <= u t_r, G y − B >= p (theory §4.1's shape)."""
    rng = np.random.default_rng(seed)
    n_y = n_groups * cells
    n_col = n_y + n_groups + 1
    rows, lo, hi = [], [], []
    lam = rng.uniform(0.5, 2.0, size=n_y)
    lower = rng.uniform(0.5, 1.0, size=n_y)
    upper = lower * rng.uniform(2.0, 5.0, size=n_y)
    for r in range(n_groups):
        js = np.arange(r * cells, (r + 1) * cells)
        rows.append({int(j): float(lam[j]) for j in js})
        lo.append(1.0)
        hi.append(1.0)
        for j in js:
            rows.append({int(j): 1.0, n_y + r: -float(lower[j])})
            lo.append(0.0)
            hi.append(INF)
            rows.append({int(j): 1.0, n_y + r: -float(upper[j])})
            lo.append(-INF)
            hi.append(0.0)
    fixed = _lp(rows, lo, hi, n_col)
    cost = np.zeros(n_col)
    cost[-1] = -1.0
    col_lo = np.zeros(n_col)
    col_lo[-1] = -INF
    fixed = LinearProgram(cost, col_lo, fixed.col_upper, fixed.A, fixed.row_lower,
                          fixed.row_upper)
    G = rng.uniform(0.0, 1.0, size=(n_points, n_y)) * (rng.random((n_points, n_y)) < 0.2)
    p = rng.uniform(0.0, 0.2, size=n_points)

    def point_rows(idx: np.ndarray):  # type: ignore[no-untyped-def]
        block = np.hstack([G[idx], np.zeros((idx.size, n_groups)), -np.ones((idx.size, 1))])
        nz = np.nonzero(block)
        return Csr.from_coo(*nz, block[nz], block.shape), p[idx], np.full(idx.size, INF)

    def violation(x: np.ndarray) -> np.ndarray:
        return p + x[-1] - G @ x[:n_y]

    return fixed, point_rows, violation, n_points


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("generate", [False, True])
def test_shifted_model_solves_to_the_same_optimum(seed: int, generate: bool) -> None:
    fixed, rows, violation, n = _margin_like(seed, n_groups=3, cells=12, n_points=80)
    initial = np.arange(0, n, 4) if generate else None
    out = {}
    for shift in (False, True):
        rg = RowGeneration(fixed, n, rows, violation, initial, tolerance=1e-9, batch=10,
                           shift=shift)
        assert (rg.shift is not None) is shift
        out[shift] = rg.run()
        assert out[shift].status is Status.OPTIMAL
    plain, shifted = out[False], out[True]
    eps = max(plain.tolerances.primal, shifted.tolerances.primal)
    # Same LP: the optima agree to what each answer's feasibility allows (every row has
    # entries of order one; B moves with a row's violation, ≤ ε_p per answer).
    assert shifted.x[-1] == pytest.approx(plain.x[-1], abs=4 * eps)
    # The mapped answer satisfies the model the caller built, rows and bounds, to ε_p (plus
    # the rounding of y = z + l t: a few ulp of the row's magnitude).
    A = Csr.of(fixed.A).toarray()
    act = A @ shifted.x
    mag = np.abs(A) @ np.abs(shifted.x)
    slack = 8 * np.finfo(float).eps * mag
    assert np.all(act >= fixed.row_lower - eps - slack)
    assert np.all(act <= fixed.row_upper + eps + slack)
    assert np.all(shifted.x >= fixed.col_lower - eps)
    all_rows, p, _ = rows(np.arange(n))
    assert np.all(all_rows @ shifted.x - p >= -max(eps, 1e-9) - 1e-12)


def test_the_margin_lineage_hands_highs_no_lower_box_rows() -> None:
    # Every cell's y_j >= t/v_max row is a bound in the model HiGHS holds; the answer is the
    # caller's y (its lower boxes hold).
    from persimon.controllers._basis import build_basis
    from persimon.controllers._margin import margin_program
    from persimon.controllers._objective_margin import point_rows
    from persimon.controllers._stages import Session

    from ._helpers import random_instance

    pb = random_instance(5, 60, 2)
    bases = [build_basis(r) for r in pb.robots]
    phis = [b.phi(r.arcs) for b, r in zip(bases, pb.robots, strict=True)]
    idx = np.arange(pb.n_points)
    mp = margin_program(point_rows(pb, phis, idx), pb.production[idx], bases)
    session = Session(mp.program)
    sh = session.rg.shift
    n_y = sum(b.size for b in bases)
    assert sh is not None
    assert sh.cols.tolist() == list(range(n_y))  # every slowness column, by its robot's t
    fixed_rows = Csr.of(mp.program.lp.A).shape[0]
    assert session.rg.h.getNumRow() == fixed_rows - n_y + mp.n_distinct
    out = session.solve("margin", mp.program, sense=-1.0)
    assert out.status is Status.OPTIMAL
    t = out.x[n_y:n_y + len(bases)]
    lower = np.concatenate([b.lower * t[r] for r, b in enumerate(bases)])
    assert np.all(out.x[:n_y] - lower >= -out.tolerances.primal)
