"""The search of synchronised plans: start plans, the LP iteration, zone moves (theory §12).

:func:`minmax_search` (screened lap vectors, multi-start over phases, the orders → LP →
certify iteration, zone-order moves) and :func:`margin_search` (the widest margin over the
seeds' zone orders). Every plan they compare is certified by exact simulation
(:func:`persimon.controllers._sync_programs.certify`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from persimon.controllers._problem import ControlProblem
from persimon.controllers._sync_lp import Layout, OrderState, Plan, ZoneSpec
from persimon.controllers._sync_programs import (
    certify,
    fast_plan,
    margin_plan,
    minmax_plan,
    phase_seed,
    seed_plan,
    verify_tol,
)
from persimon.errors import InfeasibleError
from persimon.motion import DrivableProfile, SpeedProfile

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = ["LAP_CANDIDATES", "LAP_SCREEN", "SyncOutcome", "margin_search", "minmax_search"]

FloatArray = NDArray[np.float64]

#: A step must lower the certified peak by this much (relative) to count as progress.
PROGRESS = 1e-6
#: Vectors of laps per period tried by the margin objective when the scenario does not fix them.
LAP_CANDIDATES = 3
#: Vectors of laps per period screened by the minmax objective (shortest-period plan each).
LAP_SCREEN = 12
#: Screened lap vectors that get the multi-start over phases.
LAP_FULL = 2
#: Spread phase vectors tried per lap vector, beside the greedy seeds.
PHASE_STARTS = 8
#: Distinct start plans the minmax iteration is run from.
RUNS = 3
#: Largest number of zone-order moves tried per lap vector.
MAX_SWAPS = 8
#: Largest number of LP solves of one minmax run.
MAX_LPS = 30


@dataclass(frozen=True, eq=False)
class SyncOutcome:
    """A certified synchronised plan."""

    plan: Plan
    profiles: tuple[SpeedProfile | DrivableProfile, ...]
    starts: FloatArray
    peak: float
    lp_value: float


def _no_plan(specs: Sequence[ZoneSpec], laps: Sequence[int]) -> InfeasibleError:
    names = ", ".join(f"{z.id}" for z in specs) or "none"
    msg = (
        "no conflict-free synchronised plan found within the speed limits (zones "
        f"{names}; laps per period {list(laps)}): the zone occupancies do not fit "
        "one common period; use --schedule independent with --avoid-collisions"
    )
    return InfeasibleError(msg)


def margin_search(
    problem: ControlProblem, bases: Sequence[Any], phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], candidates: Sequence[tuple[int, ...]], seeds: int,
    history: list[dict[str, Any]], deadline: float,
) -> tuple[SyncOutcome, Layout]:
    """The widest margin over the seeds' zone orders, for every lap vector (theory §12)."""
    best: tuple[SyncOutcome, Layout] | None = None
    failure = ""
    for m in candidates:
        if best is not None and time.perf_counter() > deadline:
            history.append({"stage": "time-limit"})
            break
        layout = Layout.of(bases, m)
        history.append({"stage": "laps", "laps_per_period": list(m)})
        start_plans: list[tuple[float, Plan]] = []
        for k in range(seeds):
            if start_plans and time.perf_counter() > deadline:
                history.append({"stage": "time-limit"})
                break
            sd = seed_plan(layout, specs, k)
            _, _, plan, B, iters = margin_plan(problem, layout, phis, specs, sd)
            if plan is not None:
                start_plans.append((B, plan))
                history.append({"stage": "start", "seed": k, "margin": B,
                                "lp_iterations": iters})
        if not start_plans:
            failure = str(_no_plan(specs, m))
            continue
        B, plan = max(start_plans, key=lambda bp: bp[0])
        profiles, starts, peak = certify(problem, layout, plan)
        if best is None or best[0].lp_value < B:
            best = (SyncOutcome(plan, profiles, starts, peak, B), layout)
    if best is None:
        raise InfeasibleError(failure)
    return best


def _margin_msg(min_margin: float) -> str:
    return (
        f"no synchronised plan keeps the stability margin >= {min_margin:g} field units/s "
        "(--min-margin) with conflict-free zones; lower --min-margin"
    )


def minmax_search(
    problem: ControlProblem, bases: Sequence[Any], phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], candidates: Sequence[tuple[int, ...]], min_margin: float,
    seeds: int, history: list[dict[str, Any]], deadline: float,
) -> tuple[SyncOutcome, Layout]:
    """Multi-start local search for the lowest certified peak (theory §12, "Iteration").

    1. *Screen* every candidate lap vector: the shortest-period plan for the zone orders of the
       greedy seed, certified. 2. *Multi-start over phases* on the :data:`LAP_FULL` best lap
       vectors: the other greedy seeds and :data:`PHASE_STARTS` spread phase vectors, each
       made conflict-free by the shortest-period LP and certified. 3. The minmax iteration
       from the :data:`RUNS` best distinct start plans. 4. Zone-order moves on the best.
       Every plan compared is certified by exact simulation; the result is the lowest
       certified peak met.
    """
    starts: list[tuple[float, int, Layout, Plan]] = []
    for i, m in enumerate(candidates):
        if starts and time.perf_counter() > deadline:
            history.append({"stage": "time-limit"})
            break
        layout = Layout.of(bases, m)
        plan, pk = _fast_start(problem, layout, phis, specs, seed_plan(layout, specs, 0),
                               min_margin)
        history.append({"stage": "screen", "laps_per_period": list(m), "peak": pk})
        if plan is not None:
            starts.append((pk, i, layout, plan))
    if not starts:
        layout = Layout.of(bases, candidates[0])
        alone, _ = _fast_start(problem, layout, phis, (), seed_plan(layout, (), 0), min_margin)
        if alone is None:
            # Not the zones: the coverage rows alone (margin >= min_margin) cannot be met.
            raise InfeasibleError(_margin_msg(min_margin))
        raise _no_plan(specs, candidates[0])
    starts.sort(key=_rank)
    for _, i, layout, _ in list(starts[:LAP_FULL]):
        for k in range(1, seeds + PHASE_STARTS):
            if time.perf_counter() > deadline:
                break
            sd = (seed_plan(layout, specs, k) if k < seeds
                  else phase_seed(layout, k - seeds, PHASE_STARTS))
            plan, pk = _fast_start(problem, layout, phis, specs, sd, min_margin)
            history.append({"stage": "start-fast", "laps_per_period": list(layout.laps),
                            "seed": k, "peak": pk})
            if plan is not None:
                starts.append((pk, i, layout, plan))
    starts.sort(key=_rank)
    best: tuple[SyncOutcome, Layout] | None = None
    tried: set[tuple[int, float]] = set()
    for pk, i, layout, plan in starts:
        if best is not None and (len(tried) >= RUNS or time.perf_counter() > deadline):
            break
        # Distinct starts only: seeds often agree (same lap vector, same certified peak).
        tag = (i, float(f"{pk:.9g}"))
        if tag in tried:
            continue
        tried.add(tag)
        history.append({"stage": "laps", "laps_per_period": list(layout.laps)})
        out = _minmax_run(problem, layout, phis, specs, plan, min_margin, history, deadline)
        if out is not None and (best is None or out.peak < best[0].peak * (1 - PROGRESS)):
            best = (out, layout)
    if best is None:
        raise InfeasibleError(_margin_msg(min_margin))
    layout = best[1]
    return _swap_moves(problem, layout, phis, specs, best[0], min_margin, history,
                       deadline), layout


def _rank(start: tuple[float, int, Layout, Plan]) -> tuple[float, int]:
    """Certified peak to 9 significant digits (ties are rounding), then the lap vector's rank
    (fewer laps, fewer rows)."""
    return float(f"{start[0]:.9g}"), start[1]


def _fast_start(
    problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], seed: Plan, min_margin: float,
) -> tuple[Plan | None, float]:
    """The shortest-period conflict-free plan for the zone orders of ``seed``, certified."""
    _, _, plan, _, _ = fast_plan(problem, layout, phis, specs, seed, min_margin)
    if plan is None:
        return None, float("nan")
    return plan, certify(problem, layout, plan)[2]


def _occupancies(layout: Layout, plan: Plan, z: ZoneSpec) -> list[tuple[int, float, float]]:
    """(robot, start, end) of every occupancy of zone ``z`` in ``plan``, start in [0, T)."""
    out = []
    T = plan.period
    for r, s0, s1 in zip(z.robots, z.start, z.end, strict=True):
        b, a, m = layout.bases[r], plan.alphas[r], layout.laps[r]
        t0 = float(plan.thetas[r]) + float((b.integrate([0.0], [s0]) @ a)[0])
        d = float((b.integrate([s0], [s1]) @ a)[0])
        for i in range(m):
            st = (t0 + i * T / m) % T
            out.append((r, st, st + d))
    return sorted(out, key=lambda o: o[1])


def _swap_moves(
    problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], best: SyncOutcome, min_margin: float,
    history: list[dict[str, Any]], deadline: float,
) -> SyncOutcome:
    """Zone-order moves (theory §12, step 4): let one robot pass its successor in a zone.

    For every zone and every pair of neighbouring occupancies of different robots, shift the
    first robot's phase to just after the second's exit, rebuild a start plan for the new
    orders (shortest period) and iterate; a move is kept only if its certified peak is lower.
    First improvement, repeated until no move helps, :data:`MAX_SWAPS` moves are tried, or time
    is up.
    """
    tried = 0
    improved = True
    while improved and tried < MAX_SWAPS:
        improved = False
        T = best.plan.period
        moves = []
        for z in specs:
            occ = _occupancies(layout, best.plan, z)
            for k in range(len(occ)):
                (ra, sa, _), (rb, sb, eb) = occ[k], occ[(k + 1) % len(occ)]
                if ra != rb:
                    end_b = eb if sb >= sa else eb + T
                    g = z.gap[(min(ra, rb), max(ra, rb))]
                    moves.append((ra, end_b + g - sa))
        for r, delta in moves:
            if tried >= MAX_SWAPS or time.perf_counter() > deadline:
                return best
            tried += 1
            th = best.plan.thetas.copy()
            th[r] += delta
            th -= th[0]
            cand = Plan(best.plan.alphas, th, T)
            _, _, start, _, _ = fast_plan(problem, layout, phis, specs, cand, min_margin)
            if start is None:
                history.append({"stage": "swap", "robot": r, "status": "infeasible"})
                continue
            out = _minmax_run(problem, layout, phis, specs, start, min_margin, history, deadline)
            history.append({"stage": "swap", "robot": r,
                            "peak": None if out is None else out.peak})
            if out is not None and out.peak < best.peak * (1 - PROGRESS):
                best = out
                improved = True
                break
    return best


def _minmax_run(
    problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], start: Plan, min_margin: float, history: list[dict[str, Any]],
    deadline: float,
) -> SyncOutcome | None:
    """Iterate orders → LP → certify from ``start`` while the certified peak falls."""
    profiles, starts, peak = certify(problem, layout, start)
    history.append({"stage": "minmax-start", "peak": peak})
    if not math.isfinite(peak):
        return None
    # The start plan is conflict-free and certified: the fallback if no LP step helps.
    cur = SyncOutcome(start, profiles, starts, peak, peak)
    state: OrderState | None = None
    stalls = 0
    for step in range(MAX_LPS):
        if step and time.perf_counter() > deadline:
            history.append({"stage": "time-limit"})
            break
        t1 = time.perf_counter()
        st, _, plan, z, state, changed, iters = minmax_plan(
            problem, layout, phis, specs, cur.plan, state, min_margin)
        if plan is None:
            history.append({"stage": "minmax", "status": st.value})
            break
        prof, s0, pk = certify(problem, layout, plan)
        history.append({"stage": "minmax", "lp_peak": z, "peak": pk, "orders_changed": changed,
                        "lp_iterations": iters, "seconds": time.perf_counter() - t1})
        if abs(pk - z) > verify_tol(problem, plan.period):
            history[-1]["rejected"] = "certified peak differs from the LP"
            break
        if pk > cur.peak + verify_tol(problem, plan.period):
            history[-1]["rejected"] = "certified peak rose"
            break
        # Equal peaks are kept too: the new plan's ties let the next reading flip orders.
        progress = pk < cur.peak * (1 - PROGRESS)
        cur = SyncOutcome(plan, prof, s0, pk, z)
        stalls = 0 if progress else stalls + 1
        if stalls >= 2 or (not progress and changed == 0):
            break
    return cur
