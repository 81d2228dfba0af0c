r"""Margin accounting: worst-case waiting per lap and the stability margin that survives it.

Holding time. A robot ``r'`` granted zone ``z`` at its stop point holds it until its exit and
never waits meanwhile (zones along a path are disjoint and the next stop point lies after
the exit), so it holds ``z`` for at most

.. math:: H_{r',z} = t_{r'}(\text{stop} \to \text{exit}),

its travel time from stop point to exit at its profile speeds. With braking and restart limits
(``braking``; the supervisor's physical model, ``_supervisor.py``) the robot asks at its
braking point ``q`` and, granted ``g`` seconds into its braking (``0 ≤ g ≤ T_b``, the
braking time to rest), re-accelerates from the speed left; it holds the zone for

.. math:: H_{r',z} = \max_{0 ≤ g ≤ T_b} h(g), \qquad h(g) = t_{\text{exit}}(g) − g,

on the physical motion (:class:`~persimon.motion.Leg`). At a constant speed ``v`` around the
stop (``D' = v²/(2d)``, exit beyond the ramps) ``h(g) = X/v − g + d g²/(2v) + d² g²/(2 a v)``
(``X`` the distance ``q`` → exit) is convex, so the ends give the maximum:
``t(\text{stop} \to \text{exit}) + \max(D'/v, v/(2a))``. On a varying profile the maximum is
taken over both ends and 15 grant times between them (:func:`stop_terms`).

FCFS. When ``r`` requests ``z`` at ``t_0``, every other member has at most one outstanding
request (waiting or holding); its next request comes after it has left ``z`` and driven on to
its stop point, i.e. after ``t_0``, so it is served after ``r``. Each other member is served
at most once before ``r``:

.. math:: W^{\text{fcfs}}_{r,z} = \sum_{r' \in z, r' \ne r} H_{r',z},
          \qquad \Delta_r = \sum_{z \ni r} W_{r,z}

(each zone is requested once per lap). With limits, each zone where ``r`` waits adds its own
braking and restart loss ``ℓ_{r,z}``, ``W_{r,z} += ℓ_{r,z}``: ``ℓ`` is the time a full stop
(brake to rest, restart at once, rejoin the profile) loses against the profile, computed on
the physical motion; ``v/(2d) + v/(2a)`` at a constant speed ``v``. A grant after ``τ ≤ W``
loses at most ``max(τ − T_b, 0) + ℓ ≤ W + ℓ``: a later grant leaves the robot behind an
earlier one at every point, so the loss grows with ``τ``, by exactly the extra wait once the
robot is at rest.

Tightest margin with ageing. Keys are virtual request times ``t + θ``, so ``r'`` is served
before ``r`` only for requests made before ``t_0 + X``, ``X = θ_r − θ_{r'}``. Besides its
outstanding request (if any; then its next request is at least ``g = T_{r'} − H_{r',z}``
after ``t_0``), ``r'`` requests ``z`` at most once per period ``T_{r'}``:

.. math:: N_{r,r'} = \begin{cases} 1 & X < 0 \\
          \max\bigl(1 + [X \ge g](\lfloor (X − g)/T_{r'} \rfloor + 1),\;
          \lfloor X / T_{r'} \rfloor + 1\bigr) & X \ge 0 \end{cases}

and ``W_{r,z} = Σ_{r'} N_{r,r'} H_{r',z}``; with ``θ = 0`` this is the FCFS bound.

Guaranteed margin. Waiting stretches robot ``r``'s lap to at most ``T_r + Δ_r`` while its
footprint keeps acting (which only adds coverage at the stop point; conservatively dropped):

.. math:: B_{\text{guar}} = \min_q \Bigl(\sum_r \frac{c_r(q)\,τ_r(q)}{T_r + Δ_r} − p(q)\Bigr).

Planning with it stays linear (Charnes–Cooper with ``t_r = 1/(T_r + Δ_r)``):

.. math:: \max B \;\text{s.t.}\; \sum_r c_r \sum_j Φ_{rj}(q) y_{rj} − B ≥ p(q),\quad
          \sum_j Λ_{rj} y_{rj} + Δ_r t_r = 1,\quad t_r / v_{\max,j} ≤ y_{rj} ≤ t_r / v_{\min,j}.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from persimon.avoidance._supervisor import (
    POLICIES,
    BrakingSpec,
    Supervisor,
    _braking_for,
    braking_of,
    commit_points,
    stop_speed,
)
from persimon.avoidance._zones import Zone, find_zones
from persimon.errors import InfeasibleError, InputError, SolverError
from persimon.motion import DrivableProfile, Leg, SpeedProfile, span_time

__all__ = [
    "AvoidancePlan",
    "avoidance_plan",
    "brake_stretches",
    "constant_speed_guarantee",
    "fastest_profiles",
    "guaranteed_margin",
    "holding_times",
    "margin_with_waiting",
    "plan_with_avoidance",
    "robot_margins",
    "slowest_profiles",
    "worst_case_waiting",
    "zone_waiting_bounds",
]

FloatArray = NDArray[np.float64]


def brake_stretches(zones: Sequence[Zone], profiles: Mapping[str, SpeedProfile],
                    braking: BrakingSpec) -> dict[tuple[int, str], tuple[float, float]]:
    """Per (zone, robot): distance ``D'`` (m) from the request (braking) point to the stop
    point and the speed ``v`` (m/s) just before the stop point, exactly as the supervisor
    places its request points (:func:`~persimon.avoidance._supervisor.commit_points`)."""
    commits = commit_points(zones, profiles, braking)
    return {(z.id, m.name): (commits[(z.id, m.name)][0], stop_speed(profiles[m.name], m.stop))
            for z in zones for m in z.members}


#: Grant times sampled along a braking stretch for the holding time (module docstring).
_GRANT_SAMPLES = 17


def stop_terms(zones: Sequence[Zone], profiles: Mapping[str, SpeedProfile],
               braking: BrakingSpec = None) -> dict[tuple[int, str], tuple[float, float]]:
    """Per (zone, robot): ``(H, ℓ)``, the holding time (s) once granted and the time (s) a
    full stop costs beyond its wait at rest (braking and restart), on the physical motion.

    ``H`` is the longest time from a grant to the exit over grants at the request point,
    at rest, and at ``_GRANT_SAMPLES`` times in between (while braking); ``ℓ`` is the time
    from the request point, braking to rest and restarting at once, until the robot has
    rejoined its profile, minus the profile's own time over that stretch. Without limits
    ``H`` is the travel time stop point → exit and ``ℓ = 0``.
    """
    commits = commit_points(zones, profiles, braking)
    out = {}
    for z in zones:
        for m in z.members:
            p = profiles[m.name]
            drv = p if isinstance(p, DrivableProfile) else DrivableProfile(p)
            L = drv.length
            stop = m.stop + L
            exit_u = stop + (m.entry - m.stop) % L + (m.exit - m.entry)
            b = _braking_for(braking, m.name)
            dist, dec = commits[(z.id, m.name)]
            if b is None:
                out[(z.id, m.name)] = (span_time(drv, stop, exit_u), 0.0)
                continue
            q = stop - dist
            acc = b.acceleration
            brake = Leg.stopping(drv, 0.0, q, float(drv.speed_at(q)), stop=stop, dec=dec,
                                 acc=acc)
            held = span_time(drv, q, exit_u)
            for g in np.linspace(0.0, brake.t_j, _GRANT_SAMPLES):
                s, v = brake.state(float(g))
                held = max(held, Leg.going(drv, float(g), s, v, acc=acc).time_at(exit_u)
                           - float(g))
            rest = Leg.going(drv, brake.t_j, stop, 0.0, acc=acc)
            out[(z.id, m.name)] = (held, max(rest.t_j - span_time(drv, q, rest.s_j), 0.0))
    return out


def holding_times(zones: Sequence[Zone], profiles: Mapping[str, SpeedProfile],
                  braking: BrakingSpec = None) -> dict[tuple[int, str], float]:
    """``H_{r,z}``: time (s) robot ``r`` holds zone ``z`` once granted (module docstring).

    Examples
    --------
    >>> from persimon.avoidance import ZoneMember
    >>> z = Zone(0, (ZoneMember("a", 2.0, 3.0, 1.4), ZoneMember("b", 0.5, 1.5, 9.9)))
    >>> p = {"a": SpeedProfile.constant(12.0, 0.5), "b": SpeedProfile.constant(10.0, 1.0)}
    >>> {k: round(v, 9) for k, v in holding_times([z], p).items()}   # (3 - 1.4)/0.5, 1.6/1
    {(0, 'a'): 3.2, (0, 'b'): 1.6}
    """
    return {k: h for k, (h, _) in stop_terms(zones, profiles, braking).items()}


def zone_waiting_bounds(
    zones: Sequence[Zone], profiles: Mapping[str, SpeedProfile], *, policy: str = "fcfs",
    handicaps: Mapping[str, float] | None = None,
    periods: Mapping[str, float] | None = None,
    spread: float | None = None,
    braking: BrakingSpec = None,
    request_leads: Mapping[str, float] | None = None,
) -> dict[tuple[int, str], float]:
    """``W_{r,z}``: the longest single wait (s) of robot ``r`` at zone ``z`` (module docstring).

    Parameters
    ----------
    zones, profiles
        Zone table and the controllers (holding times are at these profiles' speeds).
    policy : {"fcfs", "tightest-margin"}
    handicaps : mapping of str to float, optional
        ``θ_r`` in seconds (``tightest-margin``); default all 0.
    periods : mapping of str to float, optional
        Lower bounds on the lap times used to count repeated requests; default the
        profiles' periods.
    spread : float, optional
        Use this upper bound on every handicap difference ``θ_r − θ_r'`` (s) instead of
        ``handicaps`` (a bound valid for any margins).
    braking : Braking or mapping of str to Braking, optional
        Braking and restart limits (the supervisor's); ``None``: instantaneous stops.
    request_leads : mapping of str to float, optional
        Per robot, how long (s) before its braking point it may ask (the distributed
        runtime asks ahead so the grants are there in time; a request is ranked by when it is
        made, so another member that asks ``Λ`` early can be served first although it reaches
        its braking point up to ``Λ`` later): adds ``Σ_{r'} Λ_{r'}`` to ``W_{r,z}`` (FCFS).
    """
    if policy not in POLICIES:
        msg = f"policy must be one of {', '.join(POLICIES)} (got {policy!r})"
        raise InputError(msg)
    terms = stop_terms(zones, profiles, braking)
    H = {k: h for k, (h, _) in terms.items()}
    theta = dict(handicaps or {})
    T = dict(periods) if periods is not None else {n: p.period for n, p in profiles.items()}
    out = {}
    for z in zones:
        for m in z.members:
            w = 0.0
            for o in z.members:
                if o.name == m.name:
                    continue
                h = H[(z.id, o.name)]
                n_ahead = 1
                if policy == "tightest-margin":
                    lead_s = (spread if spread is not None
                         else theta.get(m.name, 0.0) - theta.get(o.name, 0.0))
                    if lead_s >= 0:
                        To = T[o.name]
                        g = max(To - h, 0.0)
                        a = 1 + (math.floor((lead_s - g) / To) + 1 if lead_s >= g else 0)
                        b = math.floor(lead_s / To) + 1
                        n_ahead = max(a, b)
                w += n_ahead * (h + float((request_leads or {}).get(o.name, 0.0)))
            if len(z.members) > 1:
                w += terms[(z.id, m.name)][1]
            out[(z.id, m.name)] = w
    return out


def worst_case_waiting(
    zones: Sequence[Zone], profiles: Mapping[str, SpeedProfile], *, policy: str = "fcfs",
    handicaps: Mapping[str, float] | None = None,
    periods: Mapping[str, float] | None = None,
    spread: float | None = None,
    braking: BrakingSpec = None,
    request_leads: Mapping[str, float] | None = None,
) -> dict[str, float]:
    """``Δ_r``: worst-case time lost per lap (s) of every robot, the sum over its zones.

    Robots in no zone get 0. Arguments as in :func:`zone_waiting_bounds`.
    """
    per = zone_waiting_bounds(zones, profiles, policy=policy, handicaps=handicaps,
                              periods=periods, spread=spread, braking=braking,
                              request_leads=request_leads)
    out = dict.fromkeys(profiles, 0.0)
    for (_zid, name), w in per.items():
        out[name] += w
    return out


def slowest_profiles(scenario: Any) -> dict[str, SpeedProfile]:
    """Every robot at its minimum speed limit: the longest holding times of any controller."""
    return {
        r.name: SpeedProfile(np.asarray(r.speed.breakpoints), np.asarray(r.speed.v_min))
        for r in scenario.robots
    }


def fastest_profiles(scenario: Any) -> dict[str, SpeedProfile]:
    """Every robot at its maximum speed limit ``v_max(s)`` (constant max speed)."""
    return {
        r.name: SpeedProfile(np.asarray(r.speed.breakpoints), np.asarray(r.speed.v_max))
        for r in scenario.robots
    }


def _fastest_periods(scenario: Any) -> dict[str, float]:
    return {n: p.period for n, p in fastest_profiles(scenario).items()}


def constant_speed_guarantee(scenario: Any, policy: str = "fcfs", *,
                             zones: Sequence[Zone] | None = None) -> Any:
    """Constant max speed's ``ConstantSpeedComparison``, guaranteed with ITS OWN worst-case
    waiting (:func:`guaranteed_margin`), not a plan's: "would driving flat out through the
    zones be better?"."""
    from persimon.controllers import ConstantSpeedComparison

    flat = fastest_profiles(scenario)
    margin, _ = guaranteed_margin(scenario, flat, policy, zones=zones)
    return ConstantSpeedComparison(
        float(margin), None, np.array([flat[r.name].period for r in scenario.robots])
    )


def _counted(scenario: Any) -> NDArray[np.bool_]:
    """The points that count in a margin: the controllers' definition, so both agree."""
    from persimon.controllers import counted_points

    return counted_points(scenario)


def _rates(scenario: Any, profiles: Mapping[str, SpeedProfile],
           waiting: Mapping[str, float]) -> FloatArray:
    """Per point ``Σ_r c_r τ_r / (T_r + Δ_r) − p``: the controllers' own recomputation."""
    from persimon.controllers import point_slack

    return point_slack(scenario, [profiles[r.name] for r in scenario.robots], dict(waiting))


def margin_with_waiting(scenario: Any, profiles: Mapping[str, SpeedProfile],
                        waiting: Mapping[str, float]) -> float:
    """``min_q Σ_r c_r τ_r / (T_r + Δ_r) − p`` over the counted points (field units/s)."""
    e = _rates(scenario, profiles, waiting)
    mask = _counted(scenario)
    return float(np.min(e[mask])) if mask.any() else math.inf


def robot_margins(scenario: Any, profiles: Mapping[str, SpeedProfile]) -> dict[str, float]:
    """Per robot, the tightest point margin among the points it covers (field units/s).

    ``m_r = min_{q : τ_r(q) > 0} (Σ_r' c_r' τ_r'/T_r' − p)``; the ``tightest-margin`` policy
    favours the robot with the smallest ``m_r``. A robot covering no counted point gets the
    largest margin of the team.
    """
    e = _rates(scenario, profiles, {})
    mask = _counted(scenario)
    out: dict[str, float] = {}
    for r, arcs in zip(scenario.robots, scenario.coverage(), strict=True):
        mine = mask & (np.asarray(arcs.counts()) > 0)
        out[r.name] = float(np.min(e[mine])) if mine.any() else math.inf
    finite = [v for v in out.values() if math.isfinite(v)]
    top = max(finite) if finite else 0.0
    return {k: (v if math.isfinite(v) else top) for k, v in out.items()}


def guaranteed_margin(
    scenario: Any,
    profiles: Mapping[str, SpeedProfile],
    policy: str = "fcfs",
    *,
    zones: Sequence[Zone] | None = None,
    margins: Mapping[str, float] | None = None,
    ageing: float | None = None,
    braking: BrakingSpec | str = "scenario",
) -> tuple[float, dict[str, float]]:
    """Guaranteed stability margin with stop-and-go waiting, and the waiting per lap.

    Parameters
    ----------
    scenario : Scenario
    profiles : mapping of robot name to SpeedProfile
    policy : {"fcfs", "tightest-margin"}
    zones : sequence of Zone, optional
        Default :func:`~persimon.avoidance.find_zones` of the scenario.
    margins, ageing
        As in :func:`~persimon.avoidance.supervise` (``tightest-margin`` only).
    braking : Braking, mapping, "scenario" or None
        As in :func:`~persimon.avoidance.supervise` (default: the scenario's limits).

    Returns
    -------
    margin : float
        ``B_guar`` (field units/s); positive means the field stays bounded whatever the
        supervisor makes the robots wait.
    waiting : dict of str to float
        ``Δ_r``, worst-case waiting per lap (s).
    """
    if zones is None:
        zones = find_zones(scenario)
    names = [r.name for r in scenario.robots]
    theta = None
    if policy == "tightest-margin":
        if margins is None:
            margins = robot_margins(scenario, profiles)
        sup = Supervisor(zones, policy, margins=margins, ageing=ageing)
        theta = sup.handicaps(names, [profiles[n].period for n in names])
    brk = braking_of(scenario) if isinstance(braking, str) else braking
    waiting = worst_case_waiting(zones, profiles, policy=policy, handicaps=theta, braking=brk)
    return margin_with_waiting(scenario, profiles, waiting), waiting


# --------------------------------------------------------------------------- planning




@dataclass(frozen=True, eq=False)
class AvoidancePlan:
    """Result of :func:`avoidance_plan`.

    Attributes
    ----------
    profiles : dict of str to SpeedProfile
        The chosen controllers.
    waiting : dict of str to float
        Worst-case waiting per lap ``Δ_r`` (s) of these controllers under the policy.
    guaranteed_margin : float
        ``B_guar`` of these controllers with that waiting (field units/s).
    nominal_margin : float
        Their margin without any waiting.
    policy : str
    bound : str
        ``"profile"`` (holding times at the planned speeds, iterated) or ``"any"`` (at the
        minimum speed limits: valid for every controller, no iteration needed).
    history : tuple of (float, float)
        Per iteration: (margin planned with the assumed waiting, guaranteed margin of the
        result).
    solution : Solution
        The chosen controllers as a :class:`~persimon.controllers.Solution` (the one of
        ``persimon.controllers.solve`` when they come from it), with the guarantee in its
        ``message`` and ``stats["avoidance"]``.
    """

    profiles: dict[str, SpeedProfile]
    waiting: dict[str, float]
    guaranteed_margin: float
    nominal_margin: float
    policy: str
    bound: str
    history: tuple[tuple[float, float], ...] = field(default_factory=tuple)
    solution: Any = None


def avoidance_plan(
    scenario: Any,
    *,
    policy: str = "fcfs",
    objective: str = "margin",
    iterations: int = 5,
    bound: str = "profile",
    zones: Sequence[Zone] | None = None,
    count: int | None = None,
) -> AvoidancePlan:
    """Plan controllers whose margin stays positive with worst-case waiting (theory §5).

    Starts from the plain margin optimum of :func:`persimon.controllers.solve`, then
    iterates: compute the worst-case ``Δ`` of the current controllers → solve the margin LP
    with ``Δ`` added to each period → repeat, keeping the controllers with the best
    *consistent* guaranteed margin (``Δ`` recomputed from their own speeds), so the plan is
    never worse than the plain optimum. With
    ``bound="any"`` the holding times are taken at the minimum speed limits (and request
    counts at the fastest periods), a ``Δ`` valid for every controller, so one solve gives
    a consistent plan.

    Each plan is :func:`persimon.controllers.solve` with ``waiting_per_lap=Δ`` (verified
    there against an independent recomputation).

    Raises
    ------
    InputError
        Unknown policy, bound or objective (only ``margin`` is supported).
    """
    if objective != "margin":
        msg = f"planning with avoidance supports objective 'margin' only (got {objective!r})"
        raise InputError(msg)
    if policy not in POLICIES:
        msg = f"policy must be one of {', '.join(POLICIES)} (got {policy!r})"
        raise InputError(msg)
    if bound not in ("profile", "any"):
        msg = f"bound must be 'profile' or 'any' (got {bound!r})"
        raise InputError(msg)
    if iterations < 1:
        msg = f"iterations must be >= 1 (got {iterations})"
        raise InputError(msg)
    if zones is None:
        zones = find_zones(scenario)
    names = [r.name for r in scenario.robots]
    brk = braking_of(scenario)

    def solve_with(waiting: Mapping[str, float]) -> tuple[float, dict[str, SpeedProfile], Any]:
        from persimon.controllers import Status, solve

        sol = solve(scenario, "margin", count=count, waiting_per_lap=dict(waiting))
        if sol.status is Status.INFEASIBLE:
            # No controller keeps a positive margin when every lap may last Δ_r longer: not a
            # solver failure (exit 4) but what the layout allows (the caller decides).
            per_lap = ", ".join(f"{n} {w:.4g} s" for n, w in waiting.items())
            msg = (f"with the worst-case stop-and-go waiting per lap of collision avoidance "
                   f"({policy}; {per_lap}): {sol.message}")
            raise InfeasibleError(msg, tuple(sol.infeasible_points))
        if sol.status is not Status.OPTIMAL:
            msg = f"the margin LP with waiting {dict(waiting)} failed: {sol.message}"
            raise SolverError(msg)
        profs = _driven(sol)
        return margin_with_waiting(scenario, profs, waiting), profs, sol

    def bound_of(profs: Mapping[str, SpeedProfile]) -> dict[str, float]:
        theta = None
        if policy == "tightest-margin":
            sup = Supervisor(zones, policy, margins=robot_margins(scenario, profs))
            theta = sup.handicaps(names, [profs[n].period for n in names])
        if bound == "any":
            slow = slowest_profiles(scenario)
            spread = None
            if policy == "tightest-margin":
                # Any controller: handicaps lie in [0, A] with the default horizon A = mean
                # period / 4, at most the mean period at minimum speed / 4.
                spread = float(np.mean([slow[n].period for n in names])) / 4.0
            return worst_case_waiting(zones, slow, policy=policy, spread=spread,
                                      periods=_fastest_periods(scenario), braking=brk)
        return worst_case_waiting(zones, profs, policy=policy, handicaps=theta, braking=brk)

    best: AvoidancePlan | None = None
    history: list[tuple[float, float]] = []

    def consider(planned: float, profs: dict[str, SpeedProfile], actual: dict[str, float],
                 sol: Any) -> None:
        nonlocal best
        guar = margin_with_waiting(scenario, profs, actual)
        history.append((planned, guar))
        if best is None or guar > best.guaranteed_margin:
            best = AvoidancePlan(
                profiles=profs, waiting=actual, guaranteed_margin=guar,
                nominal_margin=margin_with_waiting(scenario, profs, {}), policy=policy,
                bound=bound, solution=sol,
            )

    if bound == "any":
        waiting = bound_of(slowest_profiles(scenario))
        planned, profs, sol = solve_with(waiting)
        actual = bound_of(profs)
        consider(planned, profs, {n: max(actual[n], waiting[n]) for n in names}, sol)
    else:
        # Iteration 0 is the plain margin optimum of persimon.controllers (no waiting).
        from persimon.controllers import Status, solve

        plain = solve(scenario, "margin", count=count)
        if plain.status is Status.OPTIMAL:
            profs = _driven(plain)
            waiting = bound_of(profs)
            consider(float(plain.stability_margin), profs, waiting, plain)
        else:
            waiting = dict.fromkeys(names, 0.0)
        for _ in range(iterations):
            try:
                planned, profs, sol = solve_with(waiting)
            except InfeasibleError:
                if best is None:
                    raise
                # No controller does better against this Δ: the best plan so far stands (the
                # plain optimum at least, whose own Δ may leave it no guarantee).
                break
            actual = bound_of(profs)
            consider(planned, profs, actual, sol)
            if all(abs(actual[n] - waiting[n]) <= 1e-9 * max(1.0, waiting[n]) for n in names):
                break
            # Plan against the larger of the two so the next controllers are not optimistic.
            waiting = {n: max(actual[n], waiting[n]) for n in names}
    assert best is not None
    solution = _as_solution(scenario, best, policy, bound, history, zones)
    return AvoidancePlan(
        profiles=best.profiles, waiting=best.waiting, guaranteed_margin=best.guaranteed_margin,
        nominal_margin=best.nominal_margin, policy=policy, bound=bound,
        history=tuple(history), solution=solution,
    )


def _driven(sol: Any) -> dict[str, SpeedProfile]:
    """The motion each robot of a solution drives: its drivable profile where it has
    acceleration limits (holding times, ramps and margins are those of that motion)."""
    return {r.name: cast(SpeedProfile, r.motion if getattr(r, "limited", False) else r.profile)
            for r in sol.robots}


def _as_solution(scenario: Any, plan: AvoidancePlan, policy: str, bound: str,
                 history: Sequence[tuple[float, float]],
                 zones: Sequence[Zone] | None = None) -> Any:
    """A :class:`~persimon.controllers.Solution` carrying the plan (writable as a file).

    ``stability_margin``, ``slack`` and ``binding`` are the *guaranteed* figures: recomputed
    from the speeds with the plan's worst-case waiting ``Δ_r`` added to each period, which is
    also stored as ``stats["waiting_per_lap"]`` (written to the solution file, so
    ``load_solution`` recomputes the same margin). The margin without waiting is
    ``stats["nominal_margin"]``; the planning details are in ``stats["avoidance"]``.
    """
    import dataclasses

    from persimon.controllers import point_slack

    profs = [plan.profiles[r.name] for r in scenario.robots]
    note = (f"planned with worst-case stop-and-go waiting ({policy}, {bound} bound): "
            f"guaranteed margin {plan.guaranteed_margin:.6g} field units/s")
    waiting = {r.name: float(plan.waiting.get(r.name, 0.0)) for r in scenario.robots}
    mask = _counted(scenario)
    slack = point_slack(scenario, profs, waiting)
    margin = float(np.min(slack[mask])) if mask.any() else math.inf
    # A recomputation, not an LP optimum: binding are the points at the minimum to within
    # the float64 rounding of the recomputed slack (one term per cell of every robot).
    from persimon.controllers._tolerance import scenario_rounding_floor

    floor = scenario_rounding_floor(scenario, profs)
    binding = np.flatnonzero(mask & (slack <= margin + floor))
    constant = constant_speed_guarantee(scenario, policy, zones=zones)
    extra = {
        "waiting_per_lap": waiting,
        "nominal_margin": plan.nominal_margin,
        "avoidance": {
            "policy": policy, "bound": bound, "guaranteed_margin": plan.guaranteed_margin,
            "waiting_per_lap": dict(waiting), "history": [list(h) for h in history],
        },
    }
    sol = plan.solution
    assert sol is not None  # every candidate plan comes from persimon.controllers.solve
    return dataclasses.replace(
        sol, stability_margin=margin, slack=slack, binding=binding, constant_speed=constant,
        message=(sol.message + "; " if sol.message else "") + note,
        stats={**sol.stats, **extra},
    )


def plan_with_avoidance(
    scenario: Any,
    *,
    policy: str = "fcfs",
    objective: str = "margin",
    iterations: int = 5,
    bound: str = "profile",
    zones: Sequence[Zone] | None = None,
    count: int | None = None,
) -> tuple[Any, dict[str, float]]:
    """Controllers whose guaranteed margin with stop-and-go waiting stays positive.

    The contract for ``persimon solve``: returns ``(solution, waiting)`` — a
    :class:`~persimon.controllers.Solution` (its ``stability_margin`` and ``slack`` are the
    guaranteed ones, with ``Δ_r`` in ``stats["waiting_per_lap"]``; the margin without waiting
    is ``stats["nominal_margin"]``) and the worst-case waiting per lap ``Δ_r`` in seconds.
    See :func:`avoidance_plan` for the method and the options.
    """
    plan = avoidance_plan(scenario, policy=policy, objective=objective, iterations=iterations,
                          bound=bound, zones=zones, count=count)
    return plan.solution, dict(plan.waiting)
