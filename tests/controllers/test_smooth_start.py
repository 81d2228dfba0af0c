"""The smooth stage's primal feasible start (``_stage_smooth.start``, ``exchange``)."""

from __future__ import annotations

import numpy as np
import pytest

import persimon.controllers._stage_smooth as smooth
from persimon._sparse import Csr
from persimon.controllers import Status, solve
from persimon.controllers._highs import PRIMAL, RowGeneration
from persimon.controllers._stages import Layout, Program, Session

from ._helpers import random_instance


def _session_at_margin(seed: int, n_points: int = 60, n_robots: int = 2):  # type: ignore[no-untyped-def]
    """The margin lineage of a random instance after its first stage, and what it kept."""
    from persimon.controllers._basis import build_basis
    from persimon.controllers._margin import margin_program
    from persimon.controllers._objective_margin import point_rows
    from persimon.controllers._stages import keep_first

    pb = random_instance(seed, n_points, n_robots)
    bases = [build_basis(r) for r in pb.robots]
    phis = [b.phi(r.arcs) for b, r in zip(bases, pb.robots, strict=True)]
    idx = np.arange(pb.n_points)
    mp = margin_program(point_rows(pb, phis, idx), pb.production[idx], bases)
    session = Session(mp.program)
    first = session.solve("margin", mp.program, sense=-1.0)
    assert first.status is Status.OPTIMAL
    kept, _ = keep_first(mp.program, first, 1e-6)
    return session, kept, mp.layout, first


def test_start_pairs_each_difference_row_with_the_column_its_sign_needs() -> None:
    # Two cyclic runs over columns 0-2 and 3-4 of a 6-column program with 4 rows.
    lp_A = Csr.from_coo([0, 1, 2, 3], [0, 1, 2, 5], [1.0, 1.0, 1.0, 1.0], (4, 6))
    from persimon.controllers._highs import LinearProgram

    zeros = np.zeros(6)
    prog = Program(LinearProgram(zeros, zeros, np.full(6, np.inf), lp_A, np.zeros(4),
                                 np.zeros(4)), 0, None, None, 6, None, 0.0, 0)  # type: ignore[arg-type]
    layout = Layout((np.array([0, 1, 2]), np.array([3, 4])), zeros, np.arange(5), np.ones(5))
    x = np.array([1.0, 3.0, 2.0, 5.0, 5.0, 9.0])
    rows, cols = smooth.start(prog, layout, x)  # type: ignore[misc]
    # Δx by hand: 3-1=2, 2-3=-1, 1-2=-1 (cyclic), 5-5=0, 5-5=0; p_j is column 6+j, n_j 11+j.
    assert rows.tolist() == [4, 5, 6, 7, 8]
    assert cols.tolist() == [6, 12, 13, 9, 10]
    # The extended answer (entering columns at |Δx|, the others 0) satisfies extend's rows.
    ext = smooth.extend(prog, layout)
    assert ext is not None
    x_ext = np.zeros(ext.n_col)
    x_ext[:6] = x
    x_ext[cols] = [2.0, 1.0, 1.0, 0.0, 0.0]
    A = Csr.of(ext.lp.A).toarray()
    assert np.allclose(A[4:] @ x_ext, 0.0, atol=0.0)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_exchanged_basis_is_primal_feasible_in_highs(seed: int) -> None:
    # Zero simplex iterations from the exchanged basis: HiGHS itself reports the basic
    # solution feasible. Without the exchange (HiGHS's own extension of the basis, the new
    # rows basic at activities Δx ≠ 0) it is not.
    for exchange in (True, False):
        session, kept, layout, _ = _session_at_margin(seed)
        second = smooth.extend(kept, layout)
        assert second is not None
        assert session.x is not None
        rows, cols = smooth.start(kept, layout, session.x)  # type: ignore[misc]
        old = session.program
        k0, r0 = old.n_col, old.lp.A.shape[0]
        lp = second.lp
        session.rg.append(lp.col_lower[k0:], lp.col_upper[k0:], Csr.of(lp.A).row_slice(r0),
                          lp.row_lower[r0:], lp.row_upper[r0:], lp.cost)
        h = session.rg.h
        if exchange:
            assert session.rg.exchange(h.getNumRow() - lp.A.shape[0] + rows, cols)
        h.setOptionValue("simplex_iteration_limit", 0)
        h.setOptionValue("simplex_strategy", PRIMAL)
        h.run()
        info = h.getInfo()
        assert info.simplex_iteration_count == 0
        if exchange:
            assert info.num_primal_infeasibilities == 0
            assert info.primal_solution_status == 2  # feasible
        else:
            assert info.num_primal_infeasibilities > 0


def test_exchange_refuses_rows_that_are_not_basic() -> None:
    session, _, _, _ = _session_at_margin(4)
    rg: RowGeneration = session.rg
    basis = rg.h.getBasis()
    import highspy

    nonbasic_cols = [j for j, s in enumerate(basis.col_status)
                     if s != highspy.HighsBasisStatus.kBasic]
    basic_cols = [j for j, s in enumerate(basis.col_status)
                  if s == highspy.HighsBasisStatus.kBasic]
    nonbasic_rows = [i for i, s in enumerate(basis.row_status)
                     if s != highspy.HighsBasisStatus.kBasic]
    basic_rows = [i for i, s in enumerate(basis.row_status)
                  if s == highspy.HighsBasisStatus.kBasic]
    assert min(len(nonbasic_rows), len(nonbasic_cols), len(basic_cols), len(basic_rows)) >= 2
    idx = np.array
    assert not rg.exchange(idx(nonbasic_rows[:1]), idx(nonbasic_cols[:1]))  # row not basic
    assert not rg.exchange(idx(basic_rows[:1]), idx(basic_cols[:1]))  # column basic already
    assert not rg.exchange(idx(basic_rows[:2]), idx(nonbasic_cols[:1]))  # unequal counts
    after = rg.h.getBasis()
    assert list(after.col_status) == list(basis.col_status)
    assert list(after.row_status) == list(basis.row_status)


def _no_start(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(smooth, "start", lambda *a: None)


@pytest.mark.parametrize(("seed", "robots"), [(5, 3), (6, 1), (9, 2)])
def test_same_answer_with_and_without_the_start(
    seed: int, robots: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The tie-break makes the answer unique: the start changes the simplex path only, so the
    # speeds agree to what HiGHS's tolerances let the kept objectives move (1e-7 relative
    # here); the smooth stage runs from the exchange (fewer iterations is not asserted).
    pb = random_instance(seed, 80, robots)
    exchanged: list[bool] = []
    real = RowGeneration.exchange

    def spy(self: RowGeneration, rows: np.ndarray, cols: np.ndarray) -> bool:
        exchanged.append(real(self, rows, cols))
        return exchanged[-1]

    monkeypatch.setattr(RowGeneration, "exchange", spy)
    with_start = solve(pb, "margin")
    assert exchanged == [True]
    with monkeypatch.context() as m:
        _no_start(m)
        without = solve(pb, "margin")
    assert exchanged == [True]  # no second exchange without a start
    assert with_start.status is without.status is Status.OPTIMAL
    for a, b in zip(with_start.robots, without.robots, strict=True):
        assert np.allclose(a.profile.speed, b.profile.speed, rtol=0, atol=1e-7)
        assert a.period == pytest.approx(b.period, rel=1e-7)
    assert with_start.stability_margin == pytest.approx(without.stability_margin, abs=1e-9)


def test_prefix_minmax_and_spline_lineages_keep_highs_own_start(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Aligned cells (the prefix formulation) start their later stages on a fresh model with
    # no answer yet; the minmax stages and B-splines gain nothing from the start
    # (docs/controllers.md). All keep HiGHS's extension of the basis and the dual simplex.
    calls: list[object] = []
    monkeypatch.setattr(RowGeneration, "exchange", lambda self, r, c: calls.append(r) or False)
    aligned = solve(random_instance(8, 40, 2), "margin", basis="aligned")
    assert aligned.status is Status.OPTIMAL
    assert aligned.stats.get("formulation") == "prefix"
    minmax = solve(random_instance(7, 80, 1), "minmax")
    assert minmax.status is Status.OPTIMAL
    assert [s["stage"] for s in minmax.stats["stages"]] == ["minmax", "margin", "smooth",
                                                           "tie-break"]
    # B-splines: the margin LP on the same model, but no gain measured there.
    spline = solve(random_instance(10, 60, 2), "margin", basis="bspline", count=8)
    assert spline.status is Status.OPTIMAL
    assert [s["stage"] for s in spline.stats["stages"]] == ["margin", "smooth", "tie-break"]
    assert calls == []
