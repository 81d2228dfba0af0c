r"""``--then`` and the tie-break on the prefix-time margin LP (aligned cells, large rectangular).

The first stage (:func:`._prefix.solve_prefix_margin_lp`) merges the breakpoints no point row
refers to, which makes it fast but leaves each merged group's time to be shared out afterwards,
and it returns HiGHS's vertex: as degenerate as any cell LP, so the profile jumped between the
limits where nothing binds and changed with presolve (the demo's aligned cells: speeds 0.9 m/s
apart with presolve on and off). The later stages need every cell's own slowness, so they run
on the full program

.. math::

    \text{columns } (y, t, B, Y), \qquad
    Y_{r,j} - Y_{r,j-1} - Λ_{rj}\, y_{rj} = 0 \;(Y_{r,-1} = 0), \qquad
    \sum_r c_r(q) \sum_{[a,b)} \bigl(F_r(b) - F_r(a)\bigr)(Y) - B \ge p(q),

plus the fixed rows of :mod:`._margin` on ``(y, t)``: the point rows keep their O(arcs)
non-zeros on the prefix variables ``Y`` and the stages see the Charnes–Cooper ``y`` of the
Φ-row LP, so :mod:`._stages` (``keep``, ``--then``, the generic tie-break, row generation) applies
unchanged with the same :class:`~._stages.Layout`. The first stage's optimum ``B*`` is kept as
``B >= B*(1 − gap)`` (scaled rows); the full program is only built when ``--then`` is not
``none``.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from persimon.controllers._basis import Basis
from persimon.controllers._highs import LinearProgram, Status
from persimon.controllers._margin import MarginProgram, _fixed_rows, dedupe_rows, margin_layout
from persimon.controllers._objective import Optimum, Options
from persimon.controllers._prefix import _point_rows, prefix_optimum
from persimon.controllers._problem import ControlProblem
from persimon.controllers._stages import Program, Session, StageOutcome, gap_of, refine

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = ["MAX_STAGE_CELLS", "prefix_staged_optimum", "record_skipped"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

INITIAL_ROWS = 250
#: Above this many cells (all robots) the later stages are not run: on the full program they
#: cost 5.5 s at 3,180 cells and 25 s at 12,862 (1,000 / 4,000 points × 4 robots, against 0.08 s
#: and 0.36 s for the first stage), growing faster than the first stage does.
MAX_STAGE_CELLS = 5_000


def record_skipped(first: Optimum, name: str, then_name: str, cells: int) -> None:
    """``first.stats["stages"]``: the first stage ``name`` and ``--then`` skipped, with why."""
    first.stats["stages"] = [
        {"stage": name, "status": first.status.value, "message": first.message,
         "objective": float(first.value), "seconds": first.stats.get("lp_seconds", 0.0)},
        {"stage": then_name, "status": "skipped",
         "message": f"{cells} cells > {MAX_STAGE_CELLS}: the profile is the first LP's vertex "
                    "(not unique; use fewer or rectangular cells for --then)",
         "objective": None, "seconds": 0.0},
    ]


def _full_program(
    problem: ControlProblem, bases: list[Basis], idx: IntArray, scale: float,
    y_start: FloatArray,
) -> MarginProgram:
    """The program of the module docstring; rows divided by ``scale``; candidates all points,
    the first ones those with the least slack at the first stage's ``Y`` (``y_start``)."""
    n = len(bases)
    offsets = np.concatenate(([0], np.cumsum([b.size for b in bases]))).astype(np.intp)
    n_y = int(offsets[-1])
    n_base = n_y + n + 1  # y, t, B
    n_col = n_base + n_y  # and Y
    wait = np.asarray(problem.waiting, dtype=np.float64)
    A_fix, lo_fix, hi_fix = _fixed_rows(bases, list(offsets[:-1]), n_y, wait)
    A_fix = sps.csr_array(sps.hstack([A_fix.to_scipy(), sps.csr_array((A_fix.shape[0], n_y))]))
    # Y_{r,j} − Y_{r,j−1} − Λ_j y_j = 0.
    r_i, c_i, v_i = [], [], []
    for r, b in enumerate(bases):
        J = b.size
        rows = offsets[r] + np.arange(J)
        y_col = offsets[r] + np.arange(J)
        Y_col = n_base + offsets[r] + np.arange(J)
        r_i += [rows, rows, rows[1:]]
        c_i += [Y_col, y_col, Y_col[:-1]]
        v_i += [np.ones(J), -b.Lambda, -np.ones(J - 1)]
    link = sps.csr_array((np.concatenate(v_i), (np.concatenate(r_i), np.concatenate(c_i))),
                         shape=(n_y, n_col))
    A = sps.csr_array(sps.vstack([A_fix, link], format="csr"))
    Gc, pd, _ = dedupe_rows(_point_rows(problem, bases, idx), problem.production[idx])
    Gd = Gc.divided(scale).to_scipy()
    pd = pd / scale
    N = Gd.shape[0]
    cost = np.zeros(n_col)
    cost[n_base - 1] = -1.0  # maximise B
    col_lo = np.zeros(n_col)
    col_lo[n_base - 1] = -np.inf
    lp = LinearProgram(cost, col_lo, np.full(n_col, np.inf), A,
                       np.concatenate((lo_fix, np.zeros(n_y))),
                       np.concatenate((hi_fix, np.zeros(n_y))))

    def rows_of(sel: IntArray) -> tuple[sps.csr_array, FloatArray, FloatArray]:
        k = sel.size
        minus_b = sps.csr_array((-np.ones(k), (np.arange(k), np.zeros(k, dtype=np.intp))),
                                shape=(k, 1))
        block = sps.hstack([sps.csr_array((k, n_y + n)), minus_b, Gd[sel]], format="csr")
        return sps.csr_array(block), pd[sel], np.full(k, np.inf)

    def violation(x: FloatArray) -> FloatArray:
        return np.asarray(pd + x[n_base - 1] - Gd @ x[n_base:], dtype=np.float64)

    slack = Gd @ y_start - pd
    initial = np.argsort(slack, kind="stable")[: min(INITIAL_ROWS, N)].astype(np.intp)
    program = Program(lp, N, rows_of, violation, n_col, initial, 1e-9, INITIAL_ROWS)
    return MarginProgram(program, margin_layout(bases, offsets, n_col), offsets, N)


def prefix_staged_optimum(
    problem: ControlProblem, bases: list[Basis], counted: NDArray[np.bool_], options: Options
) -> Optimum:
    """The prefix LP's first stage, then ``options.then`` and the tie-break (module docstring)."""
    first = prefix_optimum(problem, bases, counted, options)
    if first.status is not Status.OPTIMAL or options.then is None:
        return first
    cells = sum(b.size for b in bases)
    if cells > MAX_STAGE_CELLS:
        record_skipped(first, "margin", options.then_name, cells)
        return first
    from persimon.controllers._objective_margin import staged_optimum

    t0 = time.perf_counter()
    idx = np.flatnonzero(counted)
    scale = max(float(np.max(problem.production[idx], initial=0.0)),
                max(float(np.max(r.consumption, initial=0.0)) for r in problem.robots), 1e-300)
    wait = np.asarray(problem.waiting, dtype=np.float64)
    y_start = np.concatenate([np.cumsum(b.Lambda * a) / (float(b.Lambda @ a) + wait[r])
                              for r, (b, a) in enumerate(zip(bases, first.coefficients,
                                                             strict=True))])
    mp = _full_program(problem, bases, idx, scale, y_start)
    b_star = float(first.value) / scale
    relative = options.optimality_gap
    kept = mp.program.keep(-b_star, relative * abs(b_star))
    assert first.tolerances is not None
    first_outcome = StageOutcome(
        "margin", Status.OPTIMAL, first.message, np.zeros(0), b_star,
        float(first.stats.get("lp_seconds", 0.0)), first.tolerances,
        float(first.row_tolerance) / scale, np.zeros(0, dtype=np.intp),
        int(first.stats.get("rounds", 0)), int(first.stats.get("iterations", 0)),
    )
    gap = gap_of(-b_star, relative, first_outcome, mp.program.lp.cost)
    session = Session(kept)
    outcomes = refine(session, kept, mp.layout, options.then, options.then_name, relative)
    if not outcomes or outcomes[0].status is not Status.OPTIMAL:
        return first  # the first stage's vertex, as without --then
    out = staged_optimum([first_outcome, *outcomes], float(first.value), gap * scale, scale,
                         mp, bases, None)
    out.stats.update({"formulation": "prefix", "first_stage_rows": first.stats.get("rows_used"),
                      "stages_seconds": time.perf_counter() - t0})
    return out
