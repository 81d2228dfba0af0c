"""A random speed policy against the LP controllers in the PettingZoo environment.

Run: ``python examples/rl_random_vs_lp.py [SCENARIO.yaml] [--horizon S] [--seed N]``.
Both policies drive the same scenario for the same horizon in
:class:`persimon.env.PersistentMonitoringEnv` (with the stop-and-go supervisor); the score
is the exact peak field (lower is better) and the summed reward (minus the per-step peak).
Trains nothing.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from persimon.controllers import solve
from persimon.env import PersistentMonitoringEnv, lp_policy, supervise_instant
from persimon.scenario import load_scenario
from persimon.sim import simulate


def run(env: PersistentMonitoringEnv, policy: Any) -> tuple[float, float, int, float]:
    """Peak field, summed reward, steps and steps per second of one episode."""
    obs, _ = env.reset()
    total, steps = 0.0, 0
    t0 = time.perf_counter()
    while env.agents:
        obs, rew, *_ = env.step(policy(obs))
        total += next(iter(rew.values()))
        steps += 1
    return env.peak_field, total, steps, steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?",
                    default=str(Path(__file__).with_name("minimal.yaml")))
    ap.add_argument("--horizon", type=float, default=600.0, help="seconds (default 600)")
    ap.add_argument("--interval", type=float, default=2.0, help="decision interval, s")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    sol = solve(sc)
    lp = lp_policy(sol)
    # The LP speed depends on position: its cell boundaries are decision points too.
    env = PersistentMonitoringEnv(sc, decision_interval=args.interval, horizon=args.horizon,
                                  decision_points=lp.decision_points)
    rng = np.random.default_rng(args.seed)

    def random_policy(obs: dict[str, Any]) -> dict[str, Any]:
        return {a: rng.uniform(env.action_space(a).low, env.action_space(a).high) for a in obs}

    for name, pol in (("random", random_policy), ("lp", lp)):
        peak, total, steps, rate = run(env, pol)
        print(f"{name:>6}: peak field {peak:.6f}  summed reward {total:.3f}  "
              f"({steps} steps, {rate:.0f} steps/s)")
    # The environment runs the stop-and-go supervisor online (instantaneous stops); the
    # same run offline:
    sup = supervise_instant(sc, {r.name: r.profile for r in sol.robots}, args.horizon)
    ref = simulate(sc, sup.trajectories, args.horizon)
    waits = sum(sup.stop_time(n) for n in sc.names)
    print(f"simulate of the LP solution under the supervisor: peak field "
          f"{ref.peak_field:.6f} ({waits:.1f} s of waiting)")


if __name__ == "__main__":
    main()
