"""Benchmark: environment steps per second, against one simulate() call of the same run.

Run:  .venv/bin/python benchmarks/bench_env.py [--horizon 600] [--interval 1.0]

For examples/minimal.yaml (7 points, 2 robots) and the demo scenario (about 1,900 points,
3 robots), a fixed-speed policy drives ``PersistentMonitoringEnv`` step by step for the
horizon; the baseline, in the same run, is ONE ``simulate`` of the same constant-speed
profiles (what the environment reproduces, to 1e-9). Printed: steps/s, the env's total time
over simulate's, and the peak difference. Best of 3.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from persimon.env import PersistentMonitoringEnv
from persimon.motion import SpeedProfile
from persimon.scenario import load_scenario
from persimon.sim import simulate

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--horizon", type=float, default=600.0)
    ap.add_argument("--interval", type=float, default=1.0)
    args = ap.parse_args()
    for path in (ROOT / "examples" / "minimal.yaml",
                 ROOT / "src" / "persimon" / "demo" / "scenario.yaml"):
        sc = load_scenario(path)
        speeds = {r.name: float(0.5 * (r.speed.v_min.max() + r.speed.v_max.min()))
                  for r in sc.robots}
        acts = {n: np.array([v]) for n, v in speeds.items()}
        # Without the supervisor: the baseline is plain simulate (with it, the paths of
        # minimal.yaml cross and the run has stops).
        env = PersistentMonitoringEnv(sc, decision_interval=args.interval, horizon=args.horizon,
                                      avoid_collisions=False)
        best_env, best_sim, steps = np.inf, np.inf, 0
        for _ in range(3):
            t0 = time.perf_counter()
            env.reset()
            steps = 0
            while env.agents:
                env.step(acts)
                steps += 1
            best_env = min(best_env, time.perf_counter() - t0)
            t0 = time.perf_counter()
            ref = simulate(sc, {r.name: SpeedProfile.constant(r.length, speeds[r.name])
                                for r in sc.robots}, args.horizon)
            best_sim = min(best_sim, time.perf_counter() - t0)
        print(f"{path.name}: {sc.n_points} points, {len(sc.robots)} robots, {steps} steps: "
              f"{steps / best_env:.0f} steps/s ({best_env:.3f} s); simulate {best_sim:.3f} s; "
              f"ratio env/simulate {best_env / best_sim:.1f}; "
              f"|peak difference| {abs(env.peak_field - ref.peak_field):.1e}")


if __name__ == "__main__":
    main()
