"""Warm-started re-plans of the adaptive run (theory §10): one HiGHS model kept between re-plans.

The margin LP of §4.1 in Charnes–Cooper form has the production only in the point rows'
lower bounds (``Σ_r c_r Φ_r y_r − B ≥ p``). A re-plan with a new estimate ``p̂`` therefore
changes only those bounds: the model, and the optimal basis of the last re-plan, stay in
HiGHS, and dual simplex starts from that basis (still dual feasible: the cost and the matrix
did not change). This is the first-stage margin LP alone (no second stage), so the
controller is the LP's vertex; its margin is recomputed from the returned speeds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.motion import SpeedProfile

__all__ = ["MarginReplanner"]

FloatArray = NDArray[np.float64]


class MarginReplanner:
    """The margin LP of ``problem`` for any production, warm-started between solves.

    Parameters
    ----------
    problem : ControlProblem
        Robots, arcs and consumption; its production is not used.
    warm : bool
        Keep the model and basis between :meth:`solve` calls (default). ``False`` builds a
        fresh HiGHS model for every solve (the cold baseline of the benchmark, same LP).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from persimon.controllers import ControlProblem, RobotProblem
    >>> arcs = SimpleNamespace(length=10.0, n_points=1, indptr=np.array([0, 1]),
    ...                        start=np.array([2.0]), end=np.array([3.0]))
    >>> rp = RobotProblem.constant_limits("a", arcs, np.array([1.0]), 0.5, 1.0,
    ...                                   basis="aligned")
    >>> lp = MarginReplanner(ControlProblem(np.zeros(1), (rp,), np.zeros((1, 2))))
    >>> # Slowest on the arc (2 s of T = 11 s): B = c τ / T − p = 2/11 − 0.1.
    >>> round(lp.solve(np.array([0.1]))[1], 12) == round(2 / 11 - 0.1, 12)
    True
    """

    def __init__(self, problem: Any, *, warm: bool = True) -> None:
        from persimon.controllers._basis import build_basis
        from persimon.controllers._margin import dedupe_rows, margin_program
        from persimon.controllers._objective_margin import point_rows

        self.problem = problem
        self.bases = [build_basis(r) for r in problem.robots]
        phis = [b.phi(r.arcs) for b, r in zip(self.bases, problem.robots, strict=True)]
        N = problem.n_points
        served = np.zeros(N, dtype=bool)
        for r in problem.robots:
            served |= (np.diff(np.asarray(r.arcs.indptr)) > 0) & (np.asarray(r.consumption) > 0)
        self.served = served
        G = point_rows(problem, phis, np.arange(N))
        # Rows of order one (HiGHS's tolerances are absolute): one fixed scale, from c Φ.
        self.scale = max(float(np.max(np.abs(G.data), initial=0.0)), 1e-300)
        Gs = G.divided(self.scale)
        _, _, self.group = dedupe_rows(Gs, np.zeros(N))
        self.mp = margin_program(Gs, np.zeros(N), self.bases, row_generation=False,
                                 waiting=np.asarray(problem.waiting))
        n_rows = self.mp.n_distinct
        A_pt, _, _ = self.mp.program.rows(np.arange(n_rows))
        lp = self.mp.program.lp
        from persimon._sparse import Csr, vstack
        from persimon.controllers._highs import LinearProgram

        self.lp = LinearProgram(
            lp.cost, lp.col_lower, lp.col_upper,
            vstack([Csr.of(lp.A), Csr.of(A_pt)]),
            np.concatenate((lp.row_lower, np.zeros(n_rows))),
            np.concatenate((lp.row_upper, np.full(n_rows, np.inf))),
        )
        self.first_point_row = int(lp.A.shape[0])
        self.n_rows = n_rows
        self.warm = warm
        self._h: Any = None
        self.iterations: list[int] = []

    def _model(self) -> Any:
        from persimon.controllers._highs import new_highs, pass_lp

        if self._h is None or not self.warm:
            self._h = new_highs()
            pass_lp(self._h, self.lp)
            if self.warm:  # presolve would discard the basis that carries over
                self._h.setOptionValue("presolve", "off")
        return self._h

    def solve(self, production: ArrayLike) -> tuple[str, float, list[SpeedProfile] | None]:
        """``(status, margin B, profiles)`` for ``production`` (N,), field units/s.

        ``B`` is recomputed from the returned speeds (theory §2), not read from the LP.
        Points no robot serves count only where their production is positive (as in
        :func:`persimon.controllers.counted_points`): their rows are switched off otherwise.
        """
        from persimon.controllers._highs import INF, status_of
        from persimon.controllers._verify import point_slack

        p = np.asarray(production, dtype=np.float64)
        counted = self.served | (p > 0)
        lo = np.full(self.n_rows, -np.inf)
        np.maximum.at(lo, self.group[counted], p[counted] / self.scale)
        h = self._model()
        idx = self.first_point_row + np.arange(self.n_rows, dtype=np.int32)
        h.changeRowsBounds(int(self.n_rows), idx, np.clip(lo, -INF, INF),
                           np.full(self.n_rows, INF))
        h.run()
        status, _ = status_of(h)
        self.iterations.append(int(h.getInfo().simplex_iteration_count))
        if status.value != "optimal":
            return status.value, float("nan"), None
        x = np.asarray(h.getSolution().col_value, dtype=np.float64)
        coefs, _ = self.mp.recover(x, self.bases)
        profiles = [b.render(a) for b, a in zip(self.bases, coefs, strict=True)]
        import dataclasses

        pb = dataclasses.replace(self.problem, production=p)
        slack = point_slack(pb, profiles)
        margin = float(np.min(slack[counted])) if counted.any() else float("inf")
        return "optimal", margin, profiles
