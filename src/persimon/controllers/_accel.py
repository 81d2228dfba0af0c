r"""Acceleration limits: a sequential LP on the drivable motion (docs/controllers.md).

With ``max_accel``/``max_decel`` a robot drives the :class:`~persimon.motion.DrivableProfile`
of its cell speeds: constant-acceleration ramps inside the faster of two neighbouring cells.
The time the footprint spends over a point is then

.. math::

    τ_r(q; x) = \int_{F_r(q)} \frac{ds}{v_d(s; x)}, \qquad T_r(x) = \int_0^{L_r} \frac{ds}{v_d},

in closed form on every constant-acceleration piece (``2 Δs / (v_0 + v_1)``), but no longer
linear in the slowness coefficients ``x``: each ramp adds a time correction that depends on
the speeds of the two cells it joins. Each iteration linearises the exact figures at the
current iterate ``x_k`` (forward differences of the exact functions) inside a trust region,

.. math::

    \max_{d, B} B \quad \text{s.t.} \quad g_q(x_k) + ∇g_q(x_k)\, d \ge B \;\; ∀ q, \quad
    \max(\underline{x} - x_k, -ρ x_k) \le d \le \min(\overline{x} - x_k, ρ x_k),

with ``g_q = Σ_r c_r τ_r(q)/(T_r + Δ_r) − p(q)`` (margin); ``minmax`` minimises ``P`` with
``h_q + ∇h_q d <= P`` on the exact steady-state peaks ``h_q`` and keeps
``g_q + ∇g_q d >= δ``. A step is accepted only if the figure recomputed EXACTLY on the
drivable motion of ``x_k + d`` improves (and, for minmax, its exact margin stays ``>= δ``);
otherwise the region shrinks. So every accepted iterate is a verified drivable plan, and
the figure never gets worse than at the start (the LP optimum made drivable).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from persimon.controllers._basis import Basis
from persimon.controllers._highs import (
    LinearProgram,
    Status,
    add_rows,
    new_highs,
    pass_lp,
    status_of,
)
from persimon.controllers._overlap import arc_point_index
from persimon.controllers._problem import ControlProblem, RobotProblem
from persimon.controllers._stages import TIE_BREAK_SEED, variation_rows
from persimon.controllers._verify import steady_state_peak
from persimon.motion import DrivableProfile, SpeedProfile

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = ["AccelResult", "cell_limits", "drivable", "refine"]

FloatArray = NDArray[np.float64]

#: Relative forward-difference step on a slowness coefficient: the figures are smooth in
#: ``x`` between kinks of the envelope with second derivatives of order ``1/x²``, so the
#: truncation error is ~1e-7 relative, far below any accepted improvement.
FD_STEP = 1e-7
#: Stop when the model predicts less than this relative improvement of the figure.
PRED_RTOL = 1e-9
MAX_ITERATIONS = 60
#: Stop when the figure improved by less than this (relative) over this many iterations.
STALL_RTOL = 1e-6
STALL_WINDOW = 6


@dataclass(frozen=True, eq=False)
class AccelResult:
    """Outcome of :func:`refine`: coefficients, drivable motions and exact figure."""

    coefficients: tuple[FloatArray, ...]
    motions: tuple[DrivableProfile, ...]
    value: float
    start_value: float
    stats: dict[str, Any] = field(default_factory=dict)
    feasible: bool = True


def cell_limits(r: RobotProblem, breakpoints: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The strictest ``max_accel`` and ``max_decel`` of the limit pieces each cell meets."""
    pieces = np.asarray(r.limit_breakpoints, dtype=np.float64)
    acc_p = np.asarray(r.max_accel if r.max_accel is not None else np.inf, dtype=np.float64)
    dec_p = np.asarray(r.max_decel if r.max_decel is not None else np.inf, dtype=np.float64)
    acc_p = np.broadcast_to(acc_p, (pieces.size - 1,))
    dec_p = np.broadcast_to(dec_p, (pieces.size - 1,))
    b = np.asarray(breakpoints, dtype=np.float64)
    fine = np.union1d(b, pieces)
    mid = 0.5 * (fine[:-1] + fine[1:])
    ok = np.diff(fine) >= 1e-9 * max(float(b[-1]), 1.0)
    piece = np.clip(np.searchsorted(pieces, mid, side="right") - 1, 0, pieces.size - 2)
    cell = np.clip(np.searchsorted(b, mid, side="right") - 1, 0, b.size - 2)
    acc = np.full(b.size - 1, np.inf)
    dec = np.full(b.size - 1, np.inf)
    np.minimum.at(acc, cell[ok], acc_p[piece[ok]])
    np.minimum.at(dec, cell[ok], dec_p[piece[ok]])
    return acc, dec


def drivable(r: RobotProblem, profile: SpeedProfile) -> DrivableProfile:
    """The motion robot ``r`` drives for the cell profile ``profile`` (within its limits)."""
    acc, dec = cell_limits(r, profile.breakpoints)
    return DrivableProfile(profile, acc, dec)


def motion_tau(r: RobotProblem, motion: DrivableProfile) -> FloatArray:
    """``τ_r(q)`` (s per lap) on the drivable motion, exact, shape (N,)."""
    start = np.asarray(r.arcs.start, dtype=np.float64)
    end = np.asarray(r.arcs.end, dtype=np.float64)
    per_arc = motion.time_to(end) - motion.time_to(start)
    out = np.bincount(arc_point_index(r.arcs), weights=per_arc, minlength=int(r.arcs.n_points))
    return np.asarray(out, dtype=np.float64)


class _Evaluator:
    """Exact figures of the drivable motion of coefficients ``x`` (one robot at a time)."""

    def __init__(self, problem: ControlProblem, bases: list[Basis]) -> None:
        self.problem = problem
        self.bases = bases
        self.evaluations = 0
        # Per robot: cell limits on the rendering cells and the point of every arc (fixed).
        self.limits = [
            cell_limits(r, b.render_breakpoints) for r, b in zip(problem.robots, bases, strict=True)
        ]
        self.owner = [arc_point_index(r.arcs) for r in problem.robots]

    def motion(self, k: int, x: FloatArray) -> DrivableProfile:
        self.evaluations += 1
        acc, dec = self.limits[k]
        return DrivableProfile(self.bases[k].render(x), acc, dec)

    def share(self, k: int, x: FloatArray) -> tuple[FloatArray, DrivableProfile]:
        """Robot ``k``'s ``c τ / (T + Δ)`` per point and its motion."""
        r = self.problem.robots[k]
        m = self.motion(k, x)
        per_arc = m.time_to(np.asarray(r.arcs.end)) - m.time_to(np.asarray(r.arcs.start))
        tau = np.bincount(self.owner[k], weights=per_arc, minlength=int(r.arcs.n_points))
        wait = float(np.asarray(self.problem.waiting)[k])
        return r.consumption * tau / (m.period + wait), m

    def peak(self, x: FloatArray) -> FloatArray:
        r = self.problem.robots[0]
        m = self.motion(0, x)
        return steady_state_peak(r.arcs, r.consumption, self.problem.production, m)  # type: ignore[arg-type]


#: Mantissa bits the start is rounded to (relative grid 2^-SNAP_BITS ≈ 1.5e-5).
SNAP_BITS = 16


def snap(x: FloatArray) -> FloatArray:
    """``x`` rounded to ``SNAP_BITS`` mantissa bits (a relative grid of ``2^-SNAP_BITS``).

    The sequential LP is path dependent: on the demo, starts that differ by 1e-13 end 1e-8
    apart after 40 steps and take different steps after that (measured). Its start, the cell
    LP's optimum, is reproducible only to HiGHS's rounding (1.2e-10 relative between presolve
    on and off on the demo's cells), so the start is snapped to a grid far coarser than that:
    two starts ``Δ`` apart snap to the same point unless a grid boundary falls between them,
    with probability at most ``Δ 2^SNAP_BITS`` per coefficient (about 1e-5 here).
    """
    m, e = np.frexp(np.asarray(x, dtype=np.float64))
    return np.asarray(np.ldexp(np.round(m * 2.0**SNAP_BITS) / 2.0**SNAP_BITS, e), dtype=np.float64)


def _steps(x: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Forward steps inside the box (backward where the upper bound is too close)."""
    h = FD_STEP * np.maximum(np.abs(x), 1e-12)
    return np.where(x + h <= hi, h, -h)


def _jacobian(
    f: Callable[[FloatArray], FloatArray], x: FloatArray, f0: FloatArray, h: FloatArray
) -> FloatArray:
    cols = []
    for j in range(x.size):
        xj = x.copy()
        xj[j] += h[j]
        cols.append((f(xj) - f0) / h[j])
    return np.column_stack(cols)


@dataclass(frozen=True)
class _Ties:
    """What makes a step LP's answer unique: the cyclic runs of each robot's coefficients,
    the total-variation weight of each coefficient and the fixed generic cost."""

    runs: tuple[NDArray[np.intp], ...]
    weight: FloatArray
    cost: FloatArray
    #: The step's second stage, as ``--then``: ``smooth`` (least total variation of the
    #: iterate), ``fastest`` (most laps per hour, linearised) or ``none`` (straight to the
    #: generic cost).
    then: str = "smooth"

    @classmethod
    def of(cls, bases: list[Basis], then: str = "smooth") -> _Ties:
        sizes = [b.size for b in bases]
        cuts = np.cumsum([0, *sizes])
        runs = tuple(np.arange(cuts[k], cuts[k + 1]) for k in range(len(bases)) if sizes[k] > 1)
        weight = np.concatenate([np.full(b.size, 1.0 / float(np.mean(b.upper))) for b in bases])
        u = np.random.default_rng(TIE_BREAK_SEED).uniform(0.0, 1.0, weight.size)
        return cls(runs, weight, 0.1 * (1.0 + u) * weight / weight.size, then)


def _tv_rows(x: FloatArray, ties: _Ties, n_col: int, t0: int) -> tuple[sps.csr_array, FloatArray]:
    """``t_j >= ±((x+d)_next(j) − (x+d)_j)`` over columns ``(d, ·, t)`` (``t`` from ``t0``)."""
    runs = list(ties.runs)
    A = variation_rows(runs, [t0 + c for c in runs], n_col).to_scipy()
    # t_j − σ (d_next − d_j) >= σ (x_next − x_j), σ = +1 then −1 per run.
    lo = [sign * (x[np.roll(c, -1)] - x[c]) for c in runs for sign in (1.0, -1.0)]
    return A, np.concatenate(lo) if lo else np.zeros(0)


def _binding_candidates(
    A: FloatArray, rhs: FloatArray, d_lo: FloatArray, d_hi: FloatArray, maximise: bool
) -> tuple[FloatArray, FloatArray]:
    """The rows ``A_i d − rhs_i`` that can be the smallest (``maximise``: ``B <= min_i``) or the
    largest (``P >= max_i``) for some step in the box; the others never bind, so dropping
    them changes no stage's optimum (every row is dense: this is most of the LP's cost)."""
    pos = A.clip(min=0)
    neg = A - pos
    lo = pos @ d_lo + neg @ d_hi - rhs
    hi = pos @ d_hi + neg @ d_lo - rhs
    if maximise:
        bound = float(np.min(hi))  # B cannot exceed this
        keep = lo <= bound + 1e-12 * max(1.0, abs(bound))
    else:
        bound = float(np.max(lo))  # P cannot be below this
        keep = hi >= bound - 1e-12 * max(1.0, abs(bound))
    return A[keep], rhs[keep]


def _solve_step(
    A: FloatArray,
    rhs: FloatArray,
    d_lo: FloatArray,
    d_hi: FloatArray,
    extra: tuple[FloatArray, FloatArray] | None,
    maximise: bool,
    x: FloatArray,
    ties: _Ties,
    keep: float = 0.0,
    rate: FloatArray | None = None,
) -> tuple[Status, FloatArray, float]:
    """``max B`` s.t. ``A d - B >= rhs`` (maximise) or ``min P`` s.t. ``A d - P <= rhs``,
    made unique by two more stages on the same HiGHS instance (docs/controllers.md):

    keep ``B`` (``P``) within ``keep`` of its optimum and minimise the total
    variation of ``x + d`` (weighted per robot; ``ties.then == "fastest"``: maximise the
    linearised laps per hour ``rate · d`` instead, ``rate`` the gradient of ``Σ_r 1/(T_r + Δ_r)``;
    ``"none"``: no such stage), then keep that and minimise the fixed generic cost
    ``ties.cost · d``. The step LP is as degenerate as the cell LP (a cell whose points do
    not bind can take any speed), so without them the vertex HiGHS returns, and with it the
    whole sequential LP, depends on its pivoting, presolve and threads.

    ``keep``: what the first stage may give up (:func:`refine` passes its own resolution,
    ``PRED_RTOL`` of the figure: it cannot tell smaller gains apart). ``extra = (E, e)`` adds
    rows ``E d >= e`` (the margin floor of minmax). Returns the status,
    the step and the first stage's ``B`` (``P``).
    """
    A, rhs = _binding_candidates(A, rhs, d_lo, d_hi, maximise)
    if extra is not None:  # margin-floor rows that hold for every step in the box are dropped
        E, e = extra
        low = E.clip(min=0) @ d_lo + E.clip(max=0) @ d_hi
        extra = (E[low < e], e[low < e])
    m, n = A.shape
    n_t = n if ties.runs and ties.then == "smooth" else 0
    n_col = n + 1 + n_t
    sign = 1.0 if maximise else -1.0
    pad = sps.csr_array((m, n_t))
    rows = [sps.hstack([sps.csr_array(np.column_stack((sign * A, -sign * np.ones(m)))), pad])]
    lo = [sign * rhs]
    hi = [np.full(m, np.inf)]
    if extra is not None:
        E, e = extra
        k = E.shape[0]
        rows.append(sps.hstack([sps.csr_array(E), sps.csr_array((k, 1 + n_t))]))
        lo.append(e)
        hi.append(np.full(k, np.inf))
    if n_t:
        tv, tv_lo = _tv_rows(x, ties, n_col, n + 1)
        rows.append(tv)
        lo.append(tv_lo)
        hi.append(np.full(tv_lo.size, np.inf))
    cost = np.zeros(n_col)
    cost[n] = -1.0 if maximise else 1.0
    lp = LinearProgram(
        cost,
        np.concatenate((d_lo, [-np.inf], np.zeros(n_t))),
        np.concatenate((d_hi, [np.inf], np.full(n_t, np.inf))),
        sps.csr_array(sps.vstack(rows, format="csr")),
        np.concatenate(lo),
        np.concatenate(hi),
    )
    h = new_highs(overrides=False)
    pass_lp(h, lp)
    h.run()
    status, _ = status_of(h)
    if status is not Status.OPTIMAL:
        return status, np.zeros(n), float("nan")
    sol = np.asarray(h.getSolution().col_value, dtype=np.float64)
    first = float(sol[n])
    eps = float(h.getOptionValue("primal_feasibility_tolerance")[1])
    cols = np.arange(n_col, dtype=np.int32)
    # Stage 2: B (P) kept within ``keep`` (the SLP's resolution); least variation of x + d.
    add_rows(h, sps.csr_array(([1.0], ([0], [n])), shape=(1, n_col)),
             np.array([first - keep if maximise else -np.inf]),
             np.array([np.inf if maximise else first + keep]))
    stages = []
    if n_t:
        c2 = np.zeros(n_col)
        c2[n + 1 :] = ties.weight
        stages.append(c2)
    elif ties.then == "fastest" and rate is not None:
        c2 = np.zeros(n_col)
        c2[:n] = -rate
        stages.append(c2)
    c3 = np.zeros(n_col)
    c3[:n] = ties.cost
    stages.append(c3)
    for k, c in enumerate(stages):
        h.changeColsCost(n_col, cols, c)
        h.run()
        st, _ = status_of(h)
        if st is not Status.OPTIMAL:
            break
        sol = np.asarray(h.getSolution().col_value, dtype=np.float64)
        if k + 1 < len(stages):  # keep this stage's value for the next
            v = float(c @ sol)
            add_rows(h, sps.csr_array(c[None, :]), np.array([-np.inf]),
                     np.array([v + eps * max(1.0, abs(v))]))
    return status, sol[:n], first


def refine(
    problem: ControlProblem,
    bases: list[Basis],
    coefficients: tuple[FloatArray, ...],
    counted: NDArray[np.bool_],
    objective: str = "margin",
    *,
    min_margin: float = 0.0,
    max_iterations: int = MAX_ITERATIONS,
    then: str = "smooth",
) -> AccelResult:
    """Improve the LP optimum ``coefficients`` as a drivable plan (see the module docstring).

    Returns the best verified iterate. ``value`` is its exact margin (``margin``) or peak
    (``minmax``) on the drivable motion; ``start_value`` that of the starting point.
    """
    t0 = time.perf_counter()
    ev = _Evaluator(problem, bases)
    ties = _Ties.of(bases, then)
    waiting = np.asarray(problem.waiting, dtype=np.float64)
    idx = np.flatnonzero(counted)
    p = problem.production[idx]
    n = len(problem.robots)
    xs = [
        np.clip(snap(np.asarray(a, dtype=np.float64)), b.lower, b.upper)
        for a, b in zip(coefficients, bases, strict=True)
    ]
    sizes = [x.size for x in xs]
    cuts = np.cumsum([0, *sizes])
    lo_all = np.concatenate([b.lower for b in bases])
    hi_all = np.concatenate([b.upper for b in bases])

    def shares(x_list: list[FloatArray]) -> tuple[list[FloatArray], list[DrivableProfile]]:
        out = [ev.share(k, x_list[k]) for k in range(n)]
        return [o[0][idx] for o in out], [o[1] for o in out]

    sh, motions = shares(xs)
    g = np.sum(sh, axis=0) - p
    margin = float(np.min(g)) if g.size else float("inf")
    peak_pts = ev.peak(xs[0])[idx] if objective == "minmax" else np.zeros(0)
    value = margin if objective == "margin" else float(np.max(peak_pts, initial=0.0))
    start_value = value
    scale = max(
        float(np.max(problem.production, initial=0.0)),
        max(float(np.max(r.consumption)) for r in problem.robots),
    )
    rho = 0.05
    iterations = accepted = lps = 0
    feasible = objective == "margin" or (margin >= min_margin and np.isfinite(value))
    phase = "margin" if objective == "margin" or not feasible else "minmax"
    history: list[float] = [value]
    while iterations < max_iterations and rho > 1e-7:
        iterations += 1
        x = np.concatenate(xs)
        h = _steps(x, lo_all, hi_all)
        # The margin rows' Jacobian, robot by robot (a coefficient moves only its robot's
        # share), with the period's gradient as a last row (for ``--then fastest``).
        blocks, rate_grad = [], []
        for k in range(n):

            def share_k(xk: FloatArray, k: int = k) -> FloatArray:
                share, m = ev.share(k, xk)
                return np.append(share[idx], m.period)

            J = _jacobian(share_k, xs[k], np.append(sh[k], motions[k].period),
                          h[cuts[k] : cuts[k + 1]])
            blocks.append(J[:-1])
            rate_grad.append(-J[-1] / (motions[k].period + waiting[k]) ** 2)
        G = np.hstack(blocks)
        rate = np.concatenate(rate_grad)
        d_lo = np.maximum(lo_all - x, -rho * x)
        d_hi = np.minimum(hi_all - x, rho * x)
        lps += 1
        if phase == "margin":
            keep = PRED_RTOL * max(abs(margin), 1e-3 * scale)
            status, d, model = _solve_step(G, -g, d_lo, d_hi, None, True, x, ties, keep, rate)
            current = margin
            pred = model - current
        else:
            finite = np.isfinite(peak_pts)

            def peak_rows(xk: FloatArray, keep: NDArray[np.bool_] = finite) -> FloatArray:
                return ev.peak(xk)[idx][keep]

            H = _jacobian(peak_rows, xs[0], peak_pts[finite], h)
            status, d, model = _solve_step(
                H, -peak_pts[finite], d_lo, d_hi, (G, min_margin - g), False, x, ties,
                PRED_RTOL * max(abs(value), 1e-3 * scale), rate,
            )
            current = value
            pred = current - model
        if status is not Status.OPTIMAL or not np.isfinite(pred):
            rho *= 0.25
            continue
        if pred <= PRED_RTOL * max(abs(current), 1e-3 * scale):
            if phase == "margin" and objective == "minmax" and margin >= min_margin:
                phase = "minmax"
                continue
            break
        x_new = x + d
        xs_new = [x_new[cuts[k] : cuts[k + 1]] for k in range(n)]
        sh_new, motions_new = shares(xs_new)
        g_new = np.sum(sh_new, axis=0) - p
        margin_new = float(np.min(g_new)) if g_new.size else float("inf")
        if phase == "margin":
            gain = margin_new - margin
            ok = gain > 0
        else:
            peak_new = ev.peak(xs_new[0])[idx]
            value_new = float(np.max(peak_new, initial=0.0))
            gain = value - value_new
            ok = gain > 0 and margin_new >= min_margin and np.isfinite(value_new)
        if ok:
            accepted += 1
            xs, sh, motions, g, margin = xs_new, sh_new, motions_new, g_new, margin_new
            if phase == "margin":
                value = margin if objective == "margin" else value
                if objective == "minmax" and margin >= min_margin:
                    peak_pts = ev.peak(xs[0])[idx]
                    value = float(np.max(peak_pts, initial=0.0))
                    feasible = bool(np.isfinite(value))
                    phase = "minmax" if feasible else "margin"
            else:
                peak_pts, value = peak_new, value_new
            if gain >= 0.5 * pred:
                rho = min(2.0 * rho, 1.0)
        else:
            rho *= 0.25
        # Stall: the figure moved less than STALL_RTOL over the last STALL_WINDOW iterations
        # (the tail of a trust-region SLP on a piecewise-smooth figure creeps).
        history.append(value)
        if (
            phase == objective
            and len(history) > STALL_WINDOW
            and abs(history[-1] - history[-1 - STALL_WINDOW])
            <= STALL_RTOL * max(abs(value), 1e-3 * scale)
        ):
            break
    stats = {
        "iterations": iterations,
        "accepted": accepted,
        "lps": lps,
        "evaluations": ev.evaluations,
        "seconds": time.perf_counter() - t0,
        "start_value": start_value,
        "value": value,
        "peak_accel": max(m.peak_accel for m in motions),
        "peak_decel": max(m.peak_decel for m in motions),
        "step_stages": ["margin" if objective == "margin" else "minmax",
                        *(["smooth"] if ties.then == "smooth" and ties.runs else []),
                        *(["fastest"] if ties.then == "fastest" else []), "tie-break"],
    }
    return AccelResult(tuple(xs), tuple(motions), value, start_value, stats, feasible)
