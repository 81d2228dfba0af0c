"""One agent's on-line estimate of the production rate and re-plan of its own controller.

Theory §10, distributed: an agent observes only with its own footprint and hears nothing from
the others beyond the zone protocol. At a point that only this robot covers (known from the
shared scenario geometry), an arrival of its footprint a time ``g`` after its own departure is
a gap observation ``z = p g`` (nobody else can have covered the point in between): the agent's
sensor reads the increment of the true field there (``z = p_true g + noise · N(0, 1)``, the
emulated sensor). Every ``replan_every`` laps it updates a
:class:`~persimon.sim.ProductionEstimator` and re-solves its own margin LP
(:class:`~persimon.sim._adaptive_lp.MarginReplanner`, warm-started, its own rows only): its
own points ask for ``p̂``, the points it shares for ``p̂ − (the others' contributions in the
shared initial plan)`` (the prior there: it never observes them). A re-plan with a positive
margin replaces the agent's controller at the next step where it is following its plan
outside any zone and the new plan's speed equals its current speed (within one lap; the zones
do not depend on the speeds).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["AgentEstimator"]

FloatArray = NDArray[np.float64]


class AgentEstimator:
    """The estimator and re-planner of robot ``name``; call :meth:`on_step` after each step.

    Parameters
    ----------
    scenario : Scenario
        The shared scenario (paths, footprints, consumption).
    solution : Solution
        The shared initial plan: the others' contributions at the points this robot shares.
    name : str
        This robot.
    prior : array_like (N,)
        Initial estimate ``p̂`` (field units/s).
    true_production : array_like (N,), optional
        What the emulated sensor reads (default: the scenario's production).
    replan_every : float
        Laps between re-plans (> 0).
    noise : float
        Standard deviation of each observed increment (field units).
    forgetting : float
        Forgetting factor per re-plan in (0, 1].
    seed : int, optional
        Seed of the observation noise.
    """

    def __init__(self, scenario: Any, solution: Any, name: str, prior: ArrayLike, *,
                 true_production: ArrayLike | None = None, replan_every: float = 2.0,
                 noise: float = 0.0, forgetting: float = 1.0, seed: int | None = None) -> None:
        from persimon.controllers import ControlProblem, point_slack
        from persimon.errors import InputError
        from persimon.sim import ProductionEstimator
        from persimon.sim._adaptive_lp import MarginReplanner

        if not (math.isfinite(replan_every) and replan_every > 0):
            msg = f"--replan-every must be a number of laps > 0 (got {replan_every})"
            raise InputError(msg)
        if not (math.isfinite(noise) and noise >= 0):
            msg = f"--observation-noise must be >= 0 field units (got {noise})"
            raise InputError(msg)
        names = [r.name for r in scenario.robots]
        self.index = i = names.index(name)
        base = ControlProblem.from_scenario(scenario)
        N = base.n_points
        served = [(np.diff(np.asarray(r.arcs.indptr)) > 0) & (np.asarray(r.consumption) > 0)
                  for r in base.robots]
        covered = [np.diff(np.asarray(r.arcs.indptr)) > 0 for r in base.robots]
        others_cover = np.zeros(N, dtype=bool)
        for k, cov in enumerate(covered):
            if k != i:
                others_cover |= cov
        self.mine = served[i]
        self.own = covered[i] & ~others_cover  # observable alone
        # The others' contributions c τ / T in the shared initial plan (theory §10).
        contrib = np.zeros(N)
        for k, rs in enumerate(solution.robots):
            if k != i:
                one = dataclasses.replace(base, robots=(base.robots[k],),
                                          production=np.zeros(N), waiting=None)
                contrib += point_slack(one, [rs.profile])
        self.others = contrib
        self.problem = dataclasses.replace(base, robots=(base.robots[i],), waiting=None)
        self.lp = MarginReplanner(self.problem)
        self.estimator = ProductionEstimator(np.asarray(prior, dtype=np.float64), None,
                                             forgetting)
        self.p_true = np.asarray(scenario.points.production if true_production is None
                                 else true_production, dtype=np.float64)
        self.noise = float(noise)
        self.rng = np.random.default_rng(seed)
        self.replan_every = float(replan_every)
        self.scenario = scenario
        self.name = name
        arcs = base.robots[i].arcs
        ip = np.asarray(arcs.indptr)
        pts = np.repeat(np.arange(N), np.diff(ip))
        sel = self.own[pts]
        self.arc_point = pts[sel]
        self.arc_a = np.asarray(arcs.start, dtype=np.float64)[sel]
        self.arc_b = np.asarray(arcs.end, dtype=np.float64)[sel]
        self.L = float(arcs.length)
        self.cover = np.zeros(N, np.intp)
        self.left_at = np.full(N, np.nan)
        self._s: float | None = None
        self._t = 0.0
        self._start = 0.0
        self._next_replan = 0
        self._pending: Any = None
        self.last_batch: Any = None  #: the observations of the last update
        self._deadline = 0.0  # arc length by which a pending controller is switched in
        self.obs: dict[str, list[Any]] = {k: [] for k in ("point", "time", "gap", "z")}
        self.replans: list[dict[str, Any]] = []
        self.estimates: list[list[float]] = [self.estimator.estimate().tolist()]

    def _init(self, s: float, t: float) -> None:
        inside = ((s - self.arc_a) % self.L) < (self.arc_b - self.arc_a)
        np.add.at(self.cover, self.arc_point[inside], 1)
        self._s, self._t, self._start = s, t, s
        self._next_replan = 1

    def on_step(self, agent: Any) -> None:
        """Observe the step just taken, re-plan at lap multiples, swap the controller."""
        s, t = float(agent.ref.s), float(agent.t)
        if self._s is None:
            self._init(s, t)
            return
        s0, t0 = self._s, self._t
        self._s, self._t = s, t
        if s > s0:
            self._crossings(s0, s, t0, t)
        if (s - self._start) / self.L >= self._next_replan * self.replan_every:
            self._next_replan += 1
            self._replan(t)
        if self._pending is not None:
            self._swap(agent)

    def _crossings(self, s0: float, s1: float, t0: float, t1: float) -> None:
        L = self.L
        n_in = np.floor((s1 - self.arc_a) / L) - np.floor((s0 - self.arc_a) / L)
        n_out = np.floor((s1 - self.arc_b) / L) - np.floor((s0 - self.arc_b) / L)
        if not (n_in.any() or n_out.any()):
            return
        rate = (t1 - t0) / (s1 - s0)
        events = []
        # The motion is linear within a step of a cell profile: interpolated crossing times.
        for k in np.flatnonzero(n_out > 0):
            x = self.arc_b[k] + L * math.floor((s1 - self.arc_b[k]) / L)
            events.append((t0 + (x - s0) * rate, -1, int(self.arc_point[k])))
        for k in np.flatnonzero(n_in > 0):
            x = self.arc_a[k] + L * math.floor((s1 - self.arc_a[k]) / L)
            events.append((t0 + (x - s0) * rate, 1, int(self.arc_point[k])))
        for te, kind, q in sorted(events):  # exits first at equal times
            if kind > 0:
                if self.cover[q] == 0 and not math.isnan(self.left_at[q]) and te > self.left_at[q]:
                    g = te - float(self.left_at[q])
                    z = float(self.p_true[q]) * g + self.noise * float(self.rng.standard_normal())
                    for key, v in (("point", q), ("time", te), ("gap", g), ("z", z)):
                        self.obs[key].append(v)
                self.cover[q] += 1
            else:
                self.cover[q] = max(self.cover[q] - 1, 0)
                if self.cover[q] == 0:
                    self.left_at[q] = te

    def _replan(self, t: float) -> None:
        from persimon.sim import Observations

        o = self.obs
        n = len(o["point"])
        me = np.full(n, self.index, np.intp)
        batch = Observations(
            np.asarray(o["point"], np.intp), np.asarray(o["time"], float),
            np.asarray(o["gap"], float), np.asarray(o["z"], float), me, me.copy())
        self.estimator.update(batch)
        self.last_batch = batch
        for v in o.values():
            v.clear()
        p_hat = self.estimator.estimate()
        self.estimates.append(p_hat.tolist())
        need = np.where(self.mine, np.maximum(p_hat - self.others, 0.0), 0.0)
        status, margin, profiles = self.lp.solve(need)
        ok = profiles is not None and margin > 0
        self.replans.append({"t": t, "status": status if ok else "kept previous",
                             "margin_estimated": margin, "observations": n,
                             "lp_iterations": self.lp.iterations[-1]})
        if ok:
            assert profiles is not None
            self._pending = profiles[0]
            self._deadline = self._s + self.L if self._s is not None else 0.0

    def _swap(self, agent: Any) -> None:
        """The new controller, as the robot drives it, once it follows its plan in free space."""
        if agent.ref.mode != "follow" or (agent.leg is not None and agent.leg.stage != "ahead"):
            return
        from persimon.avoidance import braking_of
        from persimon.motion import DrivableProfile, SpeedProfile
        from persimon.runtime._reference import ReferenceMotion

        b = braking_of(self.scenario)[self.name]
        # As runtime._setup.robot_motion: neighbouring cells of equal speed merged (no
        # zero-length ramp between them), then ramps at the robot's braking limits.
        prof = self._pending
        v = np.asarray(prof.speed)
        keep = np.concatenate(([True], ~np.isclose(v[1:], v[:-1], rtol=1e-9, atol=0.0)))
        bp = np.asarray(prof.breakpoints)
        prof = SpeedProfile(np.append(bp[:-1][keep], bp[-1]), v[keep])
        motion = DrivableProfile(prof, max_accel=b.acceleration, max_decel=b.deceleration)
        # Switch where the new plan's speed is the current one (to what one step of braking
        # changes), so the robot sees no speed step; after a whole lap without such a place,
        # switch anyway (the step is recorded).
        step = abs(float(motion.speed_at(agent.ref.s % self.L)) - float(agent.ref.sdot))
        if step > agent.config.deceleration * agent.config.dt and agent.ref.s < self._deadline:
            return
        lost = agent.ref.delay - agent._lap_delay0  # keep the lap's lost time continuous
        agent.profile = motion
        agent.ref = ReferenceMotion(motion, agent.ref.s, agent.config.deceleration,  # type: ignore[arg-type]
                                    agent.config.acceleration, t0=agent.t)
        agent._lap_delay0 = agent.ref.delay - lost
        self.replans[-1]["applied_at"] = agent.t
        self.replans[-1]["speed_step"] = step
        self._pending = None

    def record(self) -> dict[str, Any]:
        """What the agent learnt and re-planned (for its summary line)."""
        return {"replan_every_laps": self.replan_every, "own_points": int(self.own.sum()),
                "replans": self.replans, "estimates": self.estimates}


def attach_estimator(agent: Any, scenario_path: str, solution_path: str, *, adaptive: bool,
                     prior: str | None, replan_every: float, noise: float,
                     seed: int | None) -> None:
    """``persimon agent --adaptive --prior ...``: validate and attach an estimator."""
    from pathlib import Path

    from persimon.cli._checks import check_adaptive
    from persimon.controllers import load_solution, with_solution_starts
    from persimon.scenario import load_scenario
    from persimon.sim._adaptive import parse_prior

    prior = check_adaptive(adaptive, prior, "only an adaptive agent estimates and re-plans")
    sc = load_scenario(scenario_path)
    sol = load_solution(solution_path, sc)
    sc = with_solution_starts(sc, sol)
    design = np.asarray(sc.points.production)
    if prior.startswith("scale:"):
        p0 = parse_prior(prior, design)
    else:
        from persimon.cli._simulate import _read_values

        p0 = parse_prior(_read_values(Path(prior), design.size, "prior"), design)
    agent.estimator = AgentEstimator(sc, sol, agent.name, p0, replan_every=replan_every,
                                     noise=noise, seed=seed)
