"""One sweep point: edit the scenario, solve, simulate (with avoidance), one row."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from persimon.errors import PersimonError
from persimon.sweep._parameters import apply_scenario_parameters

__all__ = ["RESULT_COLUMNS", "run_point"]

#: The result columns of every row, after ``index``, ``key`` and the parameters.
RESULT_COLUMNS = ("status", "margin", "predicted_max_field", "peak", "waits", "periods",
                  "message", "seconds")


def _fmt(v: float | None) -> str:
    # repr round-trips a float exactly, so two runs of one point give equal text.
    return "" if v is None or not np.isfinite(v) else repr(float(v))


def run_point(scenario: Any, index: int, key: str, values: dict[str, Any],
              settings: dict[str, Any]) -> dict[str, str]:
    """Solve and simulate one point; returns its row (all values as text).

    A point whose inputs are invalid or whose LP has no solution gives a row with its
    status (``invalid``, ``infeasible``, ...) and the message, never an exception, so one
    bad point does not stop a sweep.
    """
    from persimon.controllers import solve
    from persimon.sim import simulate

    t0 = time.perf_counter()
    row = {"index": str(index), "key": key}
    for k, v in values.items():
        row[k] = " ".join(v) if isinstance(v, tuple | list) else str(v)
    out: dict[str, Any] = dict.fromkeys(RESULT_COLUMNS, "")
    try:
        sc = apply_scenario_parameters(scenario, values)
        objective = values.get("objective", "margin")
        duration = float(settings["duration"])
        policy = str(values.get("policy", settings["policy"]))
        if settings["avoid_collisions"]:
            from persimon.avoidance import plan_with_avoidance, supervise

            sol, _ = plan_with_avoidance(sc, policy=policy, objective=objective)
        else:
            sol = solve(sc, objective)
        out["status"] = sol.status.value
        out["margin"] = _fmt(sol.stability_margin)
        out["predicted_max_field"] = _fmt(sol.predicted_max_field)
        out["periods"] = " ".join(f"{r.name}={r.period!r}" for r in sol.robots)
        if sol.status.value == "optimal":
            p = np.asarray(sc.points.production, dtype=np.float64)
            err = float(values.get("true_production_error", 0.0))
            err += float(values.get("true_production_error_margin", 0.0)) * sol.stability_margin
            true_p = None if err == 0.0 else np.maximum(p + err, 0.0)
            motion: Any = sol
            waits = 0.0
            if settings["avoid_collisions"]:
                run = supervise(sc, {r.name: r.motion if r.limited else r.profile
                                     for r in sol.robots}, duration,
                                policy=policy)
                motion = run.trajectories
                waits = sum(run.stop_time(n) for n in run.trajectories)
            sim = simulate(sc, motion, duration, true_production=true_p,
                           random_production=values.get("random_production"),
                           seed=values.get("random_production_seed"),
                           samples=int(settings["samples"]))
            out["peak"] = _fmt(sim.peak_field)
            out["waits"] = _fmt(waits)
        else:
            out["message"] = " ".join(sol.message.split())
    except PersimonError as e:
        out["status"] = "invalid"
        out["message"] = " ".join(str(e).split())
    out["seconds"] = f"{time.perf_counter() - t0:.3f}"
    row.update(out)
    return row
