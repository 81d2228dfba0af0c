"""Online estimation of the production rate with re-planning (theory §10).

A robot observes the field at a point when its footprint arrives (the material it picks
up) and when the last footprint leaves (what it left behind). Between a departure at ``t0``
leaving ``Z0`` (0 if the point was cleared) and the next arrival at ``t1``, nobody covers
the point, so ``Z(t1) − Z0 = p (t1 − t0)``: linear in ``p``, or in the weights ``θ`` of a
spatial basis ``p = Φ θ``. The estimator keeps exponentially forgotten normal equations and
solves them by non-negative least squares; the controllers are re-solved from the estimate
every few laps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.errors import InputError
from persimon.motion import Trajectory
from persimon.sim._events import ArcsLike, point_events

__all__ = ["Observations", "ProductionEstimator", "observe_linear"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class Observations:
    """Arrivals after an uncovered gap: ``z = p[point] · gap`` (noise-free) at ``time``.

    ``z`` is the field at arrival minus the field the last departure left; ``robot``
    arrived, ``left_by`` was the last to leave (the same robot for an observation a robot
    can make on its own, theory §10).
    """

    point: IntArray
    time: FloatArray
    gap: FloatArray
    z: FloatArray
    robot: IntArray
    left_by: IntArray

    def subset(self, keep: NDArray[np.bool_]) -> Observations:
        """The observations where ``keep``."""
        return Observations(self.point[keep], self.time[keep], self.gap[keep], self.z[keep],
                            self.robot[keep], self.left_by[keep])


def observe_linear(
    arcs: Sequence[ArcsLike],
    consumption: FloatArray,
    production: FloatArray,
    trajectories: Sequence[Trajectory],
    t0: float,
    t1: float,
    z0: FloatArray,
    left: tuple[FloatArray, FloatArray, IntArray] | None = None,
) -> tuple[FloatArray, FloatArray, Observations, tuple[FloatArray, FloatArray, IntArray]]:
    """Exact clamped linear field over ``[t0, t1]`` with the observations it yields.

    An independent event loop (per point, in time order, vectorised over points): on each
    stretch of constant net rate ``ρ`` the field becomes ``max(0, Z + ρ Δ)`` (exact: it is
    monotone on the stretch). Returns ``(final field (N,), peak (N,), observations, left)``;
    an observation is recorded at every arrival of a footprint at an uncovered point, a
    positive time after the previous footprint left it. ``left`` = (time, field, robot) of
    each point's last departure (NaN time: none known); pass it to the next call to continue
    a run in segments (the clipped exit at ``t1`` and entry at ``t0`` meet at the same
    instant, which is no observation).
    """
    Z, peak, obs, left_out, _, _ = observe_run(arcs, consumption, production, trajectories,
                                               t0, t1, z0, left)
    return Z, peak, obs, left_out


def observe_run(
    arcs: Sequence[ArcsLike],
    consumption: FloatArray,
    production: FloatArray,
    trajectories: Sequence[Trajectory],
    t0: float,
    t1: float,
    z0: FloatArray,
    left: tuple[FloatArray, FloatArray, IntArray] | None = None,
    samples: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, Observations, tuple[FloatArray, FloatArray, IntArray],
           FloatArray, int]:
    """:func:`observe_linear` plus the largest field over points at the ``samples`` times
    (sorted, in ``[t0, t1]``) and the number of footprint events: a whole segment of the
    adaptive run from one integration.
    """
    N = int(arcs[0].n_points)
    # At equal times exits come first: a hand-over is not an observation.
    p_, t_, dc, n_, r_, n_events = point_events(arcs, trajectories, consumption, t0, t1)
    d_ = -dc  # the net rate falls by the consumption of an arriving footprint
    smp = np.zeros(0) if samples is None else np.asarray(samples, dtype=np.float64)
    S = smp.size
    # Sample times are columns of every point that change nothing (K = 0), after the events
    # at equal times; the stable sort keeps the events' own order (exits first).
    ev_kind = np.full(p_.size, -1, np.intp)
    if S:
        p_ = np.concatenate((p_, np.repeat(np.arange(N), S)))
        t_ = np.concatenate((t_, np.tile(smp, N)))
        d_ = np.concatenate((d_, np.zeros(N * S)))
        n_ = np.concatenate((n_, np.zeros(N * S, np.intp)))
        r_ = np.concatenate((r_, np.zeros(N * S, np.intp)))
        ev_kind = np.concatenate((ev_kind, np.tile(np.arange(S), N)))
        order = np.lexsort((ev_kind >= 0, t_, p_))
        p_, n_, r_, ev_kind = p_[order], n_[order], r_[order], ev_kind[order]
        t_, d_ = t_[order], d_[order]
    counts = np.bincount(p_, minlength=N)
    C = int(counts.max(initial=0))
    pos = np.arange(p_.size) - np.repeat(np.cumsum(counts) - counts, counts)
    T = np.full((N, C), t1)
    D = np.zeros((N, C))
    K = np.zeros((N, C), np.intp)  # +1 entry, -1 exit, 0 padding or sample
    R = np.zeros((N, C), np.intp)
    Q = np.full((N, C), -1, np.intp)  # sample index, -1 for an event or padding
    T[p_, pos], D[p_, pos], K[p_, pos], R[p_, pos] = t_, d_, n_, r_
    Q[p_, pos] = ev_kind
    sample_max = np.zeros(S)
    Z = np.asarray(z0, dtype=np.float64).copy()
    peak = Z.copy()
    p = np.asarray(production, dtype=np.float64)
    rate = p.copy()
    covering = np.zeros(N, np.intp)
    t_now = np.full(N, t0)
    # Time and field of the last departure; without ``left`` the history before t0 is
    # unknown, so no observation is taken from it.
    if left is None:
        left_at = np.full(N, np.nan)
        left_z = np.zeros(N)
        left_r = np.full(N, -1, np.intp)
    else:
        left_at = np.asarray(left[0], dtype=np.float64).copy()
        left_z = np.asarray(left[1], dtype=np.float64).copy()
        left_r = np.asarray(left[2], dtype=np.intp).copy()
    o_pt, o_t, o_gap, o_z, o_r, o_l = [], [], [], [], [], []
    for j in range(C):
        dt = np.maximum(T[:, j] - t_now, 0.0)
        Z = np.maximum(0.0, Z + rate * dt)
        peak = np.maximum(peak, Z)
        t_now = np.maximum(t_now, T[:, j])
        if S:
            at = Q[:, j] >= 0
            if at.any():
                np.maximum.at(sample_max, Q[at, j], Z[at])
        live = K[:, j] != 0
        # an arrival at an uncovered point left a positive time ago (a hand-over at the same
        # instant carries no information)
        with np.errstate(invalid="ignore"):
            arrive = (live & (K[:, j] > 0) & (covering == 0) & ~np.isnan(left_at)
                      & (t_now > left_at))
        if arrive.any():
            i = np.flatnonzero(arrive)
            o_pt.append(i)
            o_t.append(t_now[i])
            o_gap.append(t_now[i] - left_at[i])
            o_z.append(Z[i] - left_z[i])
            o_r.append(R[i, j])
            o_l.append(left_r[i])
        covering = covering + np.where(live, K[:, j], 0)
        rate = np.where(live, rate + D[:, j], rate)
        rate = np.where(covering == 0, p, rate)  # exact reset: no float drift when uncovered
        leave = live & (K[:, j] < 0) & (covering == 0)
        left_at = np.where(leave, t_now, np.where(live & (K[:, j] > 0), np.nan, left_at))
        left_z = np.where(leave, Z, left_z)
        left_r = np.where(leave, R[:, j], left_r)
    Z = np.maximum(0.0, Z + rate * np.maximum(t1 - t_now, 0.0))
    peak = np.maximum(peak, Z)

    def cat(x: list[Any], dtype: Any) -> Any:
        return np.concatenate(x).astype(dtype) if x else np.zeros(0, dtype)

    obs = Observations(cat(o_pt, np.intp), cat(o_t, float), cat(o_gap, float),
                       cat(o_z, float), cat(o_r, np.intp), cat(o_l, np.intp))
    return Z, peak, obs, (left_at, left_z, left_r), sample_max, n_events


@dataclass
class ProductionEstimator:
    """Non-negative least squares for ``p = Φ θ`` with exponential forgetting.

    Parameters
    ----------
    prior : ndarray (N,)
        The estimate before any observation (kept where nothing was observed).
    basis : ndarray (N, B), optional
        Spatial basis ``Φ`` (e.g. Gaussian bumps); default: one weight per point.
    forgetting : float
        Factor in ``(0, 1]``: each update first multiplies the stored normal equations by
        it, so an observation ``k`` updates old weighs ``forgetting**k`` (1: plain least
        squares over the whole history).
    """

    prior: FloatArray
    basis: FloatArray | None = None
    forgetting: float = 1.0
    _AtA: Any = field(default=None, init=False, repr=False)
    _Atb: Any = field(default=None, init=False, repr=False)
    _n_obs: Any = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.prior = np.asarray(self.prior, dtype=np.float64).copy()
        if not (0 < self.forgetting <= 1):
            msg = f"forgetting factor must be in (0, 1] (got {self.forgetting})"
            raise InputError(msg)
        N = self.prior.size
        if self.basis is None:
            self._AtA = np.zeros(N)
            self._Atb = np.zeros(N)
        else:
            B = np.asarray(self.basis, dtype=np.float64)
            if B.ndim != 2 or B.shape[0] != N:
                msg = f"basis must have shape ({N}, B) (got {B.shape})"
                raise InputError(msg)
            self.basis = B
            self._AtA = np.zeros((B.shape[1], B.shape[1]))
            self._Atb = np.zeros(B.shape[1])
        self._n_obs = np.zeros(N, np.intp)

    def update(self, obs: Observations) -> None:
        """Forget once, then add the observations ``z ≈ gap · (Φ θ)[point]``."""
        self._AtA *= self.forgetting
        self._Atb *= self.forgetting
        if obs.point.size == 0:
            return
        obs = obs.subset(obs.gap > 0)
        np.add.at(self._n_obs, obs.point, 1)
        if self.basis is None:
            np.add.at(self._AtA, obs.point, obs.gap**2)
            np.add.at(self._Atb, obs.point, obs.gap * obs.z)
        else:
            A = obs.gap[:, None] * self.basis[obs.point]
            self._AtA += A.T @ A
            self._Atb += A.T @ obs.z

    @property
    def observed(self) -> NDArray[np.bool_]:
        """Points with at least one observation."""
        return np.asarray(self._n_obs > 0)

    def estimate(self) -> FloatArray:
        """The current ``p̂`` (N,): NNLS where observed, the prior elsewhere."""
        if self.basis is None:
            with np.errstate(invalid="ignore", divide="ignore"):
                p = np.where(self._AtA > 0, self._Atb / np.where(self._AtA > 0, self._AtA, 1), 0)
            return np.where(self.observed, np.maximum(p, 0.0), self.prior)
        # NNLS on the normal equations through their Cholesky factor (A^T A = L L^T):
        # min ||L^T θ − L^{-1} A^T b|| has the same minimiser as the full problem.
        G = self._AtA + 1e-12 * np.trace(self._AtA) / max(1, self._AtA.shape[0]) * np.eye(
            self._AtA.shape[0])
        try:
            Lc = np.linalg.cholesky(G)
        except np.linalg.LinAlgError:
            return self.prior.copy()
        from scipy.optimize import nnls  # ~0.1 s to import: only adaptive runs need it

        theta, _ = nnls(Lc.T, np.linalg.solve(Lc, self._Atb))
        est = np.asarray(self.basis @ theta)
        return np.where(self.observed, est, self.prior)


def parse_prior(spec: str | ArrayLike, production: FloatArray) -> FloatArray:
    """``scale:K`` (K times the scenario's production) or an array (N,) of rates."""
    if isinstance(spec, str):
        if spec.startswith("scale:"):
            try:
                k = float(spec[6:])
            except ValueError:
                k = float("nan")
            if not (np.isfinite(k) and k >= 0):
                msg = f"--prior scale:K needs a number K >= 0 (got {spec!r})"
                raise InputError(msg)
            return k * np.asarray(production, dtype=np.float64)
        msg = f"--prior must be scale:K or a file (got {spec!r})"
        raise InputError(msg)
    a = np.asarray(spec, dtype=np.float64)
    if a.shape != np.shape(production) or not np.all(np.isfinite(a)) or np.any(a < 0):
        msg = f"--prior must hold one rate >= 0 per point, {np.size(production)} (got {a.shape})"
        raise InputError(msg)
    return a
