"""The variance-optimised controller against the linear field's controller and constant speed.

For the Kalman variance field (theory §9), on the hot-spot circle of
``examples/kalman_hotspot.yaml`` with production for the linear LP, prints the certified
steady-state variance peak of three controllers for several sensor qualities ``V``; then the
same for two robots on crossing circles (synchronised schedule, theory §12), against the
linear field's synchronised minmax and margin plans evaluated on the Kalman field:

    .venv/bin/python scripts/kalman_study.py
"""

from __future__ import annotations

import time

import numpy as np

from persimon.controllers import solve_kalman
from persimon.scenario import scenario_from_dict


def _doc(V: float) -> dict:
    xs = np.arange(-2.5, 2.51, 0.5)
    xy = [[float(x), float(y)] for y in xs for x in xs]
    return {
        "points": {"xy": xy, "production": {"base": 0.01, "bumps": [
            {"center": [2.0, 0.0], "sigma": 0.6, "amplitude": 0.2}]}},
        "robots": [{"name": "r1", "path": {"circle": {"center": [0, 0], "radius": 2.0}},
                    "footprint": {"radius": 2.1}, "consumption": 1.0,
                    "speed": {"min": 0.1, "max": 1.0},
                    "basis": {"kind": "rectangular", "count": 30}}],
        "field": {"model": "kalman", "measurement_noise": V, "process_noise": {
            "base": 0.01, "bumps": [{"center": [2.0, 0.0], "sigma": 0.5, "amplitude": 2.0}]}},
    }


def _two(V: float, step: float) -> dict:
    # Two circles of radius 2 centred at (∓1, 0) crossing at (0, ±√3): two zones; the hot
    # spot at (2, 0) on the right one; grid points within 1.4 m of a path.
    xs = np.arange(-3.5, 3.51, step)
    xy = np.array([[x, y] for y in xs for x in xs])
    d = np.minimum(np.abs(np.hypot(xy[:, 0] + 1, xy[:, 1]) - 2),
                   np.abs(np.hypot(xy[:, 0] - 1, xy[:, 1]) - 2))
    xy = xy[d < 1.4]
    return {
        "points": {"xy": xy.tolist(), "production": {"base": 0.01, "bumps": [
            {"center": [2.0, 0.0], "sigma": 0.6, "amplitude": 0.2}]}},
        "robots": [{"name": f"r{k}", "path": {"circle": {"center": [c, 0], "radius": 2.0}},
                    "footprint": {"radius": 1.5}, "consumption": 1.0, "laps_per_period": 1,
                    "speed": {"min": 0.1, "max": 1.0},
                    "basis": {"kind": "rectangular", "count": 24}}
                   for k, c in enumerate((-1.0, 1.0))],
        "field": {"model": "kalman", "measurement_noise": V, "process_noise": {
            "base": 0.01, "bumps": [{"center": [2.0, 0.0], "sigma": 0.5, "amplitude": 2.0}]}},
    }


def two_robots() -> None:
    print()
    print("| V (variance·s) | points | linear sync minmax | linear sync margin | "
          "variance-optimised (sync) | accepted steps | supervised stops (s) | seconds |")
    print("|---|---|---|---|---|---|---|---|")
    for V, step in ((0.5, 0.5), (5.0, 0.5), (20.0, 0.5), (100.0, 0.5)):
        sc = scenario_from_dict(_two(V, step))
        t0 = time.perf_counter()
        sol = solve_kalman(sc)
        dt = time.perf_counter() - t0
        st = sol.stats["start_peaks"]
        stops = sum(sol.stats["supervised_stop_seconds"].values())
        print(f"| {V:g} | {sc.n_points} | {st.get('linear_minmax_controller', float('nan')):.4g}"
              f" | {st.get('linear_margin_controller', float('nan')):.4g} | "
              f"**{sol.predicted_max_field:.4g}** | {sol.stats['accepted_steps']} | {stops:g} | "
              f"{dt:.1f} |")


def main() -> None:
    print("| V (variance·s) | constant max speed | linear-field margin controller | "
          "variance-optimised | accepted steps | seconds |")
    print("|---|---|---|---|---|---|")
    for V in (0.5, 5.0, 20.0, 100.0):
        t0 = time.perf_counter()
        sol = solve_kalman(scenario_from_dict(_doc(V)))
        dt = time.perf_counter() - t0
        st = sol.stats["start_peaks"]
        print(f"| {V:g} | {st['constant_max_speed']:.4g} | "
              f"{st.get('linear_margin_controller', float('nan')):.4g} | "
              f"**{sol.predicted_max_field:.4g}** | {sol.stats['accepted_steps']} | {dt:.1f} |")
    two_robots()


if __name__ == "__main__":
    main()
