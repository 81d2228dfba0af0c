"""Speed control for the Kalman variance field (theory §9): a certified sequential LP.

The steady-state variance peak of one robot is a smooth function of the time it spends on
each arc and gap, and those times are linear in the slowness coefficients ``α`` of any basis
(``t(s) = Σ_j α_j ∫_0^s β_j``). Each step linearises every point's peak at the iterate
(complex-step derivatives of the exact lap map: exact to rounding, no finite-difference
step to choose), solves the LP

.. math::

    \\min_{α, z} z \\quad \\text{s.t.} \\quad P_i(α^0) + ∇P_i(α^0)^T (α - α^0) \\le z,
    \\quad \\max(l, (1-Δ)α^0) \\le α \\le \\min(u, (1+Δ)α^0),

and accepts the candidate only if the steady-state peak recomputed by the simulator's own
periodic computation (:func:`persimon.sim.kalman_lap_peaks`, an independent code path)
falls; otherwise the trust region ``Δ`` halves. The certified peak therefore never rises.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import unique
from persimon._sparse import as_scipy
from persimon.controllers._basis import Basis, build_basis
from persimon.controllers._highs import Status
from persimon.controllers._problem import ControlProblem
from persimon.controllers._solution import ConstantSpeedComparison, RobotSolution, Solution
from persimon.controllers._verify import counted_points, point_slack
from persimon.errors import InfeasibleError, InputError
from persimon.motion import SpeedProfile

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = ["KALMAN_OBJECTIVE", "lap_peaks", "solve_kalman"]

FloatArray = NDArray[np.float64]
KALMAN_OBJECTIVE = "variance"
_H = 1e-30  # complex step: the derivative is Im f(x + ih) / h, exact to rounding


def _cover_coeffs(W: Any, info: Any, t: Any) -> tuple[Any, Any]:
    """Off-diagonal entries ``(W t g, I t g)`` of the normalised Riccati map (complex-safe)."""
    x = t * np.sqrt(W * info)
    small = np.abs(x) < 1e-4
    xs = np.where(small, 1.0, x)
    g = np.where(small, 1.0 - x * x / 3.0 + 2.0 * x**4 / 15.0, np.tanh(xs) / xs)
    return W * t * g, info * t * g


def _cover_step(a: Any, b: Any, c: Any, d: Any, p: Any, q: Any) -> tuple[Any, Any, Any, Any]:
    """Compose the covered stretch ``P -> (P + p) / (q P + 1)`` after ``(a, b; c, d)``,
    renormalised by the largest entry (a Möbius map is defined up to a factor)."""
    a, b, c, d = a + p * c, b + p * d, q * a + c, q * b + d
    s = np.maximum.reduce([np.abs(a.real), np.abs(b.real), np.abs(c.real), np.abs(d.real)])
    return a / s, b / s, c / s, d / s


def _fixed_point(a: Any, b: Any, c: Any, d: Any) -> Any:
    """The attracting fixed point of ``P -> (a P + b) / (c P + d)``: the root >= 0 of
    ``c P² + (d − a) P − b = 0``, in the form without cancellation on either side of d = a
    (complex inputs carry complex-step derivatives through)."""
    dm = d - a
    disc = np.sqrt(dm * dm + 4.0 * b * c)
    pos = dm.real > 0
    num = np.where(pos, 2.0 * b, -dm + disc)
    den = np.where(pos, dm + disc, 2.0 * c)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.abs(den) > 0, num / np.where(np.abs(den) > 0, den, 1.0), 0.0)


def _lap_peak(W: FloatArray, info: FloatArray, G: Any, C: Any) -> Any:
    """Steady-state peak of points with ``m`` arcs: ``G, C`` (..., n, m) gap/cover times.

    The lap map from the exit of the last arc is the product of the gap maps
    ``[[1, W g], [0, 1]]`` and the cover maps ``[[1, W c f], [I c f, 1]]``; its fixed point
    ``c P² + (d − a) P − b = 0`` is the variance there, and the peak is the largest value on
    re-entry. Works on complex input (complex-step derivatives).
    """
    a = np.ones(G.shape[:-1], dtype=G.dtype)
    b = np.zeros_like(a)
    c = np.zeros_like(a)
    d = np.ones_like(a)
    m = G.shape[-1]
    for k in range(m):
        wg = W * G[..., k]
        a, b = a + wg * c, b + wg * d
        p, q = _cover_coeffs(W, info, C[..., k])
        a, b, c, d = _cover_step(a, b, c, d, p, q)
    P = _fixed_point(a, b, c, d)
    best = np.full(P.shape, -np.inf)
    out = np.zeros_like(P)
    for k in range(m):
        P = P + W * G[..., k]
        take = P.real > best
        best = np.where(take, P.real, best)
        out = np.where(take, P, out)
        p, q = _cover_coeffs(W, info, C[..., k])
        P = (P + p) / (q * P + 1.0)
    return out


class _Geometry:
    """Arc entry/exit times of every served point as linear maps of the coefficients."""

    def __init__(self, problem: ControlProblem, basis: Basis, W: FloatArray, info: FloatArray):
        r = problem.robots[0]
        arcs = r.arcs
        L = float(r.length)
        indptr = np.asarray(arcs.indptr, dtype=np.intp)
        start = np.asarray(arcs.start, dtype=np.float64)
        end = np.asarray(arcs.end, dtype=np.float64)
        counts = np.diff(indptr)
        self.served = np.flatnonzero(counts > 0)
        self.never = np.flatnonzero((counts == 0) & (W > 0))
        zeros = np.zeros(start.size)
        lam = np.asarray(basis.integrate(np.zeros(1), np.array([L])).toarray()).ravel()
        self.lam = lam
        E = as_scipy(basis.integrate(zeros, start))
        wrap = end > L
        self.E = E
        self.X = as_scipy(basis.integrate(zeros, np.where(wrap, end - L, end)))
        self.wrapped = wrap.astype(np.float64)  # exit times past L add one period
        self.groups: dict[int, NDArray[np.intp]] = {}
        for m in unique(counts[self.served]):
            self.groups[int(m)] = self.served[counts[self.served] == m]
        self.indptr = indptr
        self.W = W
        self.info = info
        self.n_points = counts.size

    def times(self, alpha: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        T = float(self.lam @ alpha)
        return self.E @ alpha, self.X @ alpha + self.wrapped * T, T

    def peaks(self, alpha: FloatArray, grad: bool = False) -> tuple[FloatArray, Any]:
        """Per-point peak ``(N,)`` (0 where not served) and, with ``grad``, ``∇α`` (N, n)."""
        e, x, T = self.times(alpha)
        peak = np.zeros(self.n_points)
        rows: list[Any] = []
        for m, pts in self.groups.items():
            k0 = self.indptr[pts][:, None] + np.arange(m)[None, :]
            en, ex = e[k0], x[k0]
            G = np.empty_like(en)
            G[:, 0] = en[:, 0] + T - ex[:, -1]
            G[:, 1:] = en[:, 1:] - ex[:, :-1]
            Cv = ex - en
            W, info = self.W[pts], self.info[pts]
            if not grad:
                peak[pts] = _lap_peak(W, info, G, Cv).real
                continue
            D = np.concatenate([G, Cv], axis=1).astype(np.complex128)
            batch = np.repeat(D[None], 2 * m + 1, axis=0)
            for q in range(2 * m):
                batch[q + 1, :, q] += 1j * _H
            val = _lap_peak(W, info, batch[..., :m], batch[..., m:])
            peak[pts] = val[0].real
            d = val[1:].imag / _H  # (2m, n): ∂peak/∂gap_k then ∂peak/∂cover_k
            dG, dC = d[:m].T, d[m:].T
            # e_k enters gap_k (+) and cover_k (−); x_k enters cover_k (+) and the next gap (−);
            # the period T (Λ·α) enters gap_0 (+) and every wrapped exit.
            wE = dG - dC
            wX = dC - np.roll(dG, -1, axis=1)
            wT = dG[:, 0] + (wX * self.wrapped[k0]).sum(axis=1)
            n = pts.size
            pe = sps.csr_array((wE.ravel(), (np.repeat(pts, m), k0.ravel())),
                               shape=(self.n_points, self.E.shape[0]))
            px = sps.csr_array((wX.ravel(), (np.repeat(pts, m), k0.ravel())),
                               shape=(self.n_points, self.E.shape[0]))
            rows.append(sps.csr_array(pe @ self.E + px @ self.X))
            rows.append(sps.csr_array((wT, (pts, np.zeros(n, np.intp))),
                                      shape=(self.n_points, 1)) @ sps.csr_array(self.lam[None, :]))
        if not grad:
            return peak, None
        J = rows[0]
        for extra in rows[1:]:
            J = J + extra
        return peak, sps.csr_array(J)


def lap_peaks(problem: ControlProblem, profile: SpeedProfile, W: FloatArray,
              info: FloatArray) -> FloatArray:
    """Certified steady-state variance peak per point of one robot's profile (simulator code).

    Uses :func:`persimon.sim.kalman_lap_peaks` on the arc entry/exit times of the profile,
    independently of the SLP's own lap map.
    """
    from persimon.sim import kalman_lap_peaks

    r = problem.robots[0]
    arcs = r.arcs
    indptr = np.asarray(arcs.indptr, dtype=np.intp)
    start = np.asarray(arcs.start, dtype=np.float64)
    end = np.asarray(arcs.end, dtype=np.float64)
    T = profile.period
    L = profile.length
    t_start = profile.time_to(start)
    t_end = np.where(end > L, T + profile.time_to(np.maximum(end - L, 0.0)),
                     profile.time_to(np.minimum(end, L)))
    per = [(t_start[indptr[i]:indptr[i + 1]], t_end[indptr[i]:indptr[i + 1]])
           for i in range(indptr.size - 1)]
    pk, _ = kalman_lap_peaks(per, T, W, info)
    return np.where(np.diff(indptr) > 0, pk, np.where(W > 0, np.inf, 0.0))


def solve_kalman(
    scenario: Any,
    *,
    basis: str | None = None,
    count: int | None = None,
    degree: int | None = None,
    max_iterations: int = 80,
    start: SpeedProfile | None = None,
) -> Solution:
    """Speeds that minimise the steady-state peak of the Kalman variance field (theory §9).

    Several robots: the synchronised schedule (one common period, planned phases,
    conflict-free zones; :func:`persimon.controllers._kalman_sync.solve_kalman_synchronised`).
    One robot: starts from the better (certified) of constant maximum speed, the linear
    field's margin-optimal controller, and ``start`` if given; then the certified sequential LP
    of the module docstring. ``predicted_max_field`` is the certified steady-state variance
    peak; ``stats`` records the peak at every accepted step and the starting candidates'.

    Raises
    ------
    InputError
        Not a Kalman scenario.
    InfeasibleError
        A point with process noise > 0 that the robot never covers (its variance grows
        without bound whatever the speeds).
    """
    t0 = time.perf_counter()
    fm = getattr(scenario, "field_model", None)
    if fm is None or not fm.is_kalman:
        msg = "the variance objective needs a scenario with field.model: kalman"
        raise InputError(msg)
    problem = ControlProblem.from_scenario(scenario, basis=basis, count=count, degree=degree)
    from persimon.controllers._problem import limited_robots

    limited = limited_robots(problem)
    if limited:
        # Its plans are cell profiles: a robot with limits could not drive them, and the
        # certified peak would not be that of the motion it drives. Refuse, never ignore.
        msg = (
            f"--objective variance does not plan acceleration limits yet (its certified peak "
            f"is that of cell speeds); robots with speed.max_accel / max_decel (a quadrotor "
            f"model sets them): {', '.join(limited)}; drop the limits to plan cell speeds"
        )
        raise InputError(msg)
    if len(scenario.robots) > 1:
        return _synchronised(scenario, problem, fm)
    r = problem.robots[0]
    W = np.asarray(fm.process_noise, dtype=np.float64)
    info = 1.0 / np.asarray(fm.measurement_noise, dtype=np.float64)
    b = build_basis(r)
    geo = _Geometry(problem, b, W, info)
    if geo.never.size:
        i = int(geo.never[0])
        names = ", ".join(problem.point_label(int(j)) for j in geo.never[:5])
        msg = (
            f"{names} {'is' if geo.never.size == 1 else 'are'} never covered by "
            f"{r.name} but ha{'s' if geo.never.size == 1 else 've'} process noise > 0 "
            f"(field.process_noise[{i}] = {W[i]:g}): the variance there grows without bound "
            "whatever the speeds; move the path or enlarge the footprint"
        )
        raise InfeasibleError(msg)
    lower = np.asarray(b.lower, dtype=np.float64)
    upper = np.asarray(b.upper, dtype=np.float64)

    def certify(alpha: FloatArray) -> float:
        return float(np.max(lap_peaks(problem, b.render(alpha), W, info), initial=0.0))

    candidates: dict[str, FloatArray] = {"constant_max_speed": lower.copy()}
    if np.any(problem.production > 0) and np.all(r.v_min > 0):
        from persimon.controllers._solve import solve

        lin = solve(problem, "margin")
        if lin.status is Status.OPTIMAL and lin.robots[0].coefficients is not None:
            candidates["linear_margin_controller"] = np.asarray(lin.robots[0].coefficients)
        elif lin.status is Status.OPTIMAL:
            candidates["linear_margin_controller"] = 1.0 / np.asarray(lin.robots[0].profile.speed)
    if start is not None:
        candidates["start"] = np.clip(1.0 / np.asarray(start.speed), lower, upper)
    scores = {}
    for name, a in list(candidates.items()):
        if a.size != b.size:
            del candidates[name]
            continue
        scores[name] = certify(a)
    first = min(scores, key=lambda k: scores[k])
    alpha = candidates[first].copy()
    best = scores[first]
    history = [best]
    delta = 0.5
    accepted = rejected = 0
    for _ in range(max_iterations):
        if delta < 1e-6:
            break
        lin_peak, J = geo.peaks(alpha, grad=True)
        lo = np.maximum(lower, alpha * (1 - delta))
        hi = np.minimum(upper, alpha * (1 + delta))
        served = geo.served
        n = alpha.size
        Jm = sps.csr_array(J[served])
        A = sps.hstack([Jm, -np.ones((served.size, 1))], format="csr")
        rhs = Jm @ alpha - lin_peak[served]
        c = np.zeros(n + 1)
        c[-1] = 1.0
        from scipy.optimize import linprog  # ~0.1 s to import: only the Kalman SLP needs it

        res = linprog(c, A_ub=A, b_ub=rhs, bounds=[*zip(lo, hi, strict=True), (None, None)],
                      method="highs")
        if res.status != 0:
            delta /= 2
            rejected += 1
            continue
        cand = np.clip(np.asarray(res.x[:n]), lower, upper)
        score = certify(cand)
        if score < best * (1 - 1e-12):
            alpha, best = cand, score
            history.append(best)
            accepted += 1
            delta = min(0.5, delta * 1.5)
        else:
            delta /= 2
            rejected += 1
    profile = b.render(alpha)
    per_point = lap_peaks(problem, profile, W, info)
    slack_lin = point_slack(problem, [profile])
    mask = counted_points(problem)
    margin = float(np.min(slack_lin[mask])) if mask.any() else float("inf")
    peak = float(np.max(per_point, initial=0.0))
    binding = np.flatnonzero(per_point >= peak * (1 - 1e-9))
    stats: dict[str, Any] = {
        "field": "kalman",
        "start": first,
        "start_peaks": scores,
        "peak_history": history,
        "accepted_steps": accepted,
        "rejected_steps": rejected,
        "seconds": time.perf_counter() - t0,
        "basis_sizes": [b.size],
    }
    info_d: dict[str, Any] = {"kind": r.basis, "count": b.size, "degree": r.degree,
                              "merge_tolerance": r.merge_tolerance}
    coef = knots = None
    if not b.is_cells:
        coef, knots = alpha, b.knots
    else:
        info_d["degree"] = 0
    robot = RobotSolution(r.name, r.length, profile, profile.period, info_d, coef, knots)
    vmax = SpeedProfile(r.limit_breakpoints, r.v_max)
    cs_slack = point_slack(problem, [vmax])
    constant = ConstantSpeedComparison(
        float(np.min(cs_slack[mask])) if mask.any() else float("inf"),
        float(np.max(lap_peaks(problem, vmax, W, info), initial=0.0)),
        np.array([vmax.period]),
    )
    return Solution(
        KALMAN_OBJECTIVE, Status.OPTIMAL, margin, peak, (robot,), slack_lin, binding, constant,
        f"certified steady-state variance peak {peak:.6g} after {accepted} accepted steps "
        f"(started from {first.replace('_', ' ')}: {scores[first]:.6g})",
        (), best, 0.0, stats,
    )


def _synchronised(scenario: Any, problem: ControlProblem, fm: Any) -> Solution:
    """Several robots: the synchronised variance plan with the scenario's zones and gaps."""
    from persimon.avoidance import braking_of, find_zones
    from persimon.controllers._kalman_sync import solve_kalman_synchronised
    from persimon.controllers._schedule import brake_distances, gaps_of

    return solve_kalman_synchronised(
        problem, np.asarray(fm.process_noise), np.asarray(fm.measurement_noise),
        zones=find_zones(scenario), gap=gaps_of(scenario),
        laps=[getattr(r, "laps_per_period", None) for r in scenario.robots],
        brake=brake_distances(scenario), braking=braking_of(scenario),
    )
