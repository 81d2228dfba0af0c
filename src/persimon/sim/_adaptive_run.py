"""``simulate_adaptive``: robots that learn the production rate and re-plan (theory §10)."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.errors import InputError, SolverError
from persimon.motion import Trajectory
from persimon.sim._adaptive import ProductionEstimator, observe_run
from persimon.sim._adaptive_lp import MarginReplanner
from persimon.sim._result import SimulationResult
from persimon.sim._simulate import field_inputs, simulate_arrays

__all__ = ["simulate_adaptive"]

FloatArray = NDArray[np.float64]


def _contributions(base: Any, profiles: list[Any]) -> FloatArray:
    """``c_r τ_r(q) / T_r`` of every robot at every point (R, N) under ``profiles``."""
    from persimon.controllers import point_slack

    out = []
    for r, prof in enumerate(profiles):
        one = dataclasses.replace(base, robots=(base.robots[r],),
                                  production=np.zeros(base.n_points), waiting=None)
        out.append(point_slack(one, [prof]))
    return np.asarray(out)


def _continue(profile: Any, s: float, duration: float, t0: float) -> Trajectory:
    """The profile's motion from unwrapped arc length ``s`` at ``t0`` (laps kept in ``s``)."""
    L = float(profile.length)
    laps = np.floor(s / L)
    rest = s - laps * L
    if rest >= L * (1 - 1e-12):  # a lap boundary reached up to rounding
        laps, rest = laps + 1, 0.0
    tr = Trajectory.from_profile(profile, start=rest, duration=duration, t0=t0)
    return Trajectory(tr.t, tr.s + laps * L, L, tr.v, tr.a)


def simulate_adaptive(
    scenario: Any,
    prior: ArrayLike,
    duration: float,
    *,
    replan_every: float = 1.0,
    true_production: ArrayLike | None = None,
    noise: float = 0.0,
    forgetting: float = 1.0,
    basis: ArrayLike | None = None,
    seed: int | None = None,
    initial_field: ArrayLike = 0.0,
    samples_per_segment: int = 50,
    max_segments: int | None = None,
    distributed: bool = False,
    warm_start: bool = False,
    verify: bool = False,
) -> SimulationResult:
    """Exact simulation of robots that estimate ``p`` on line and re-solve the margin LP.

    The robots start with the controllers the margin LP gives for ``prior``. After every
    ``replan_every`` laps (of the slowest robot) they update the estimate from what they
    observed (:class:`ProductionEstimator`; observations ``z = p · gap + noise·N(0, 1)``)
    and re-solve the LP with it; a re-plan that finds no stabilising controller for the
    estimate keeps the previous one (recorded). With ``distributed`` every robot keeps its
    own estimator, fed only by the observations it can make alone (it arrived after its own
    departure), and re-plans only its own controller: the one-robot margin LP whose rows ask
    it for ``p̂_r − (the others' contributions in the shared initial plan)`` (theory §10; no
    guarantee at shared points when several robots re-plan, so the true margin of the joint
    controllers is recomputed and recorded at every re-plan). A robot whose own LP finds no
    stabilising controller keeps its previous one (``kept`` lists them). The field itself is
    the true one (``true_production``, default the scenario's), integrated exactly.

    With ``warm_start`` every re-plan re-solves the first-stage margin LP on one HiGHS model
    kept between re-plans, changing only the point rows' bounds (:class:`MarginReplanner`;
    the controller is the LP's vertex, without the second stage ``solve`` adds); each re-plan
    records its simplex iterations and seconds.

    Each segment is integrated once, by the observing integrator (:func:`observe_run`, which
    also samples ``max_field``); with ``verify`` the simulator integrates it again and the
    final field, per-point peaks and samples must agree to 1e-9 (relative to the field).

    Returns
    -------
    SimulationResult
        The whole run; ``metadata["adaptive"]`` records every re-plan (time, status, the
        margin the LP expected under ``p̂`` and the true margin of the controller under the
        true ``p``) and ``p̂`` after every update (``estimate_times``, ``estimates``).
    """
    from persimon.controllers import ControlProblem, Status, point_slack, solve
    from persimon.controllers._verify import counted_points

    if getattr(scenario, "field_model", None) is not None and scenario.field_model.is_kalman:
        msg = "--adaptive estimates the production of the linear field (got field.model: kalman)"
        raise InputError(msg)
    duration = float(duration)
    if not (np.isfinite(duration) and duration > 0):
        msg = f"--duration must be a time > 0 s (got {duration})"
        raise InputError(msg)
    if not (np.isfinite(replan_every) and replan_every > 0):
        msg = f"--replan-every must be a number of laps > 0 (got {replan_every})"
        raise InputError(msg)
    if not (np.isfinite(noise) and noise >= 0):
        msg = f"--observation-noise must be >= 0 field units (got {noise})"
        raise InputError(msg)
    arcs = scenario.coverage()
    N = scenario.n_points
    c = np.stack([np.asarray(r.consumption, dtype=np.float64) for r in scenario.robots])
    z0, p_true = field_inputs(N, scenario.points.production, initial_field, true_production)
    p_prior = np.asarray(prior, dtype=np.float64)
    R = len(scenario.robots)
    bas = None if basis is None else np.asarray(basis)
    ests = [ProductionEstimator(p_prior, bas, forgetting) for _ in range(R if distributed else 1)]
    rng = np.random.default_rng(seed)
    base = ControlProblem.from_scenario(scenario)
    mask = counted_points(base)

    truth = dataclasses.replace(base, production=p_true)

    def true_margin(profs: list[Any]) -> float:
        return float(np.min(point_slack(truth, profs)[mask]))

    warm = MarginReplanner(base) if warm_start and not distributed else None

    def plan(p_hat: FloatArray) -> tuple[Any, float, float]:
        if warm is not None:
            _, m, profs = warm.solve(p_hat)
            if profs is None or not m > 0:  # no stabilising controller: as solve's INFEASIBLE
                return None, float("nan"), float("nan")
            return tuple(profs), m, true_margin(profs)
        sol = solve(dataclasses.replace(base, production=p_hat), "margin")
        if sol.status is not Status.OPTIMAL:
            return None, float("nan"), float("nan")
        return sol.profiles, sol.stability_margin, true_margin(list(sol.profiles))

    profiles, m_hat, m_true = plan(p_prior)
    kept: list[str] = []
    contrib = None
    if profiles is not None and distributed:
        contrib = _contributions(base, list(profiles))

    owns = [dataclasses.replace(base, robots=(rob,), waiting=None) for rob in base.robots]
    warm_own = [MarginReplanner(o) for o in owns] if warm_start and distributed else None

    def plan_own(p_hats: list[FloatArray], current: list[Any]) -> tuple[Any, float, float]:
        assert contrib is not None
        out = list(current)
        kept.clear()
        margins = []
        for r in range(R):
            rob = base.robots[r]
            ip = np.asarray(rob.arcs.indptr)
            mine = (np.diff(ip) > 0) & (np.asarray(rob.consumption) > 0)
            # Each robot assumes the others keep their initial contributions (it cannot hear
            # of their re-plans); a floor at its own initial contribution at shared points
            # would make every re-plan infeasible (B <= 0 rows), so there is none: see §10.
            others = contrib.sum(axis=0) - contrib[r]
            need = np.where(mine, np.maximum(p_hats[r] - others, 0.0), 0.0)
            if warm_own is not None:
                _, m, profs = warm_own[r].solve(need)
                if profs is not None and m > 0:
                    out[r] = profs[0]
                    margins.append(m)
                else:
                    kept.append(rob.name)
                continue
            sol = solve(dataclasses.replace(owns[r], production=need), "margin")
            if sol.status is Status.OPTIMAL:
                out[r] = sol.profiles[0]
                margins.append(sol.stability_margin)
            else:
                kept.append(rob.name)
        if not margins:
            return None, float("nan"), float("nan")
        return out, float(min(margins)), true_margin(out)

    if profiles is None:
        msg = (
            "no stabilising controller exists for the prior production (--prior); start from "
            "a prior the robots can keep bounded"
        )
        raise SolverError(msg)
    replans: list[dict[str, Any]] = [
        {"t": 0.0, "status": "optimal", "margin_estimated": m_hat, "margin_true": m_true,
         "periods": [p.period for p in profiles]}
    ]
    est_times: list[float] = [0.0]
    estimates: list[list[float]] = [p_prior.tolist()]
    names = tuple(r.name for r in scenario.robots)
    s_now = [float(r.start) for r in scenario.robots]
    t = 0.0
    Z = z0
    parts: list[list[Trajectory]] = [[] for _ in names]
    times, maxf = [], []
    peak = z0.copy()
    n_events = 0
    left: tuple[FloatArray, FloatArray, Any] | None = None
    segments = 0
    while t < duration * (1 - 1e-12) and (max_segments is None or segments < max_segments):
        segments += 1
        seg = min(replan_every * max(p.period for p in profiles), duration - t)
        trs = [_continue(p, s, seg, t) for p, s in zip(profiles, s_now, strict=True)]
        # One integration per segment: the observing integrator also samples the field.
        seg_t = np.linspace(t, t + seg, samples_per_segment)
        Z_new, seg_peak, obs, left, seg_max, seg_events = observe_run(
            arcs, c, p_true, trs, t, t + seg, Z, left, seg_t)
        if verify:
            res = simulate_arrays(arcs, c, p_true, trs, seg, t_start=t, initial_field=Z,
                                  samples=samples_per_segment, names=names)
            scale = max(1.0, float(np.max(res.final_field, initial=0.0)))
            worst = max(float(np.max(np.abs(a - b), initial=0.0)) for a, b in (
                (Z_new, res.final_field), (seg_peak, res.peak_per_point),
                (seg_max, res.max_field)))
            if worst > 1e-9 * scale:
                msg = "internal check failed: the observing integrator disagrees with simulate"
                raise SolverError(msg)
        if noise > 0 and obs.z.size:
            obs = dataclasses.replace(obs, z=obs.z + noise * rng.standard_normal(obs.z.size))
        if distributed:
            for r, e in enumerate(ests):
                e.update(obs.subset((obs.robot == r) & (obs.left_by == r)))
        else:
            ests[0].update(obs)
        times.append(seg_t)
        maxf.append(seg_max)
        peak = np.maximum(peak, seg_peak)
        n_events += seg_events
        for k, tr in enumerate(trs):
            parts[k].append(tr)
        Z = Z_new
        s_now = [float(tr.s[-1]) for tr in trs]
        t += seg
        p_hats = [e.estimate() for e in ests]
        est_times.append(t)
        estimates.append(p_hats[0].tolist() if not distributed else
                         [p.tolist() for p in p_hats])
        if t >= duration * (1 - 1e-12) or (max_segments is not None and segments >= max_segments):
            break
        t_lp = time.perf_counter()
        if distributed:
            new, m_hat, m_true = plan_own(p_hats, list(profiles))
        else:
            new, m_hat, m_true = plan(p_hats[0])
        replans.append({"t": t, "status": "optimal" if new is not None else "kept previous",
                        "kept": list(kept), "margin_estimated": m_hat, "margin_true": m_true,
                        "periods": [p.period for p in (new or profiles)],
                        "seconds": time.perf_counter() - t_lp})
        if warm_start:
            its = [w.iterations[-1] for w in ([warm] if warm is not None else warm_own or [])
                   if w is not None and w.iterations]
            replans[-1]["lp_iterations"] = its
        if new is not None:
            profiles = new
    all_t = np.concatenate(times)
    all_m = np.concatenate(maxf)
    keep = np.concatenate([[True], np.diff(all_t) > 0])
    return SimulationResult(
        duration=t,
        peak_field=float(peak.max(initial=0.0)),
        final_field=Z,
        peak_per_point=peak,
        times=all_t[keep],
        max_field=all_m[keep],
        robot_names=names,
        trajectories=tuple(Trajectory.concatenate(p) for p in parts),
        n_coverage_events=n_events,
        metadata={
            "production": "deterministic",
            "adaptive": {
                "replan_every_laps": replan_every,
                "observation_noise": noise,
                "forgetting": forgetting,
                "distributed": distributed,
                "warm_start": warm_start,
                "seed": seed,
                "replans": replans,
                "estimate_times": est_times,
                "estimates": estimates,
            },
        },
    )
