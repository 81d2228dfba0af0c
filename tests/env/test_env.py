"""The PettingZoo / Gymnasium environments against the API checkers, hand-derived fields and
the exact simulator."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

from persimon.controllers import solve
from persimon.env import PersistentMonitoringEnv, SingleRobotEnv, lp_policy
from persimon.errors import InputError
from persimon.motion import SpeedProfile
from persimon.scenario import scenario_from_dict
from persimon.sim import simulate

from ._cases import DOC

# One robot on a 4 m square (L = 16 m), one point at (2, 0) on its first side: a footprint of
# radius 0.5 covers it on the arc [1.5, 2.5] m.
ONE = {
    "points": {"xy": [[2.0, 0.0]], "production": 0.1},
    "robots": [{"name": "r", "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},
                "footprint": {"radius": 0.5}, "consumption": 2.0,
                "speed": {"min": 0.1, "max": 1.0}}],
}


def test_hand_derived_field_at_one_metre_per_second() -> None:
    # From s = 0, Z = 0 at 1 m/s: the point fills at p = 0.1 until the entry at t = 1.5
    # (Z = 0.15), empties at c - p = 1.9, stays 0 until the exit at 2.5, then fills for
    # T - τ = 15 s until the next entry at 17.5: Z = 1.5, the peak. It empties by
    # 17.5 + 1.5 / 1.9 < 18.5, so at t = 20 it has filled 1.5 s since the exit: Z = 0.15.
    env = PersistentMonitoringEnv(scenario_from_dict(ONE), decision_interval=2.0, horizon=20.0)
    obs, _ = env.reset()
    rewards = []
    while env.agents:
        obs, rew, _, trunc, _ = env.step({"r": np.array([1.0])})
        rewards.append(rew["r"])
    assert len(rewards) == 10
    assert trunc["r"]
    assert env.peak_field == pytest.approx(1.5, abs=1e-12)
    assert env.field.tolist() == pytest.approx([0.15], abs=1e-12)
    # The step [16, 18] holds the peak; the step [0, 2] reaches 0.15 at the entry.
    assert rewards[8] == pytest.approx(-1.5, abs=1e-12)
    assert rewards[0] == pytest.approx(-0.15, abs=1e-12)
    assert obs["r"]["position"].tolist() == pytest.approx([4.0])  # 20 m = one lap + 4 m
    assert obs["r"]["time"].tolist() == [20.0]
    # At s = 4 the footprint covers nothing: one slot (the most it ever covers), padded.
    assert obs["r"]["footprint"].tolist() == [-1.0]


def test_speed_is_clipped_to_the_limits() -> None:
    env = PersistentMonitoringEnv(scenario_from_dict(ONE), decision_interval=2.0, horizon=4.0)
    env.reset()
    obs, *_ = env.step({"r": np.array([5.0])})
    assert obs["r"]["speed"].tolist() == [1.0]
    assert obs["r"]["position"].tolist() == pytest.approx([2.0])
    obs, *_ = env.step({"r": np.array([0.0])})
    assert obs["r"]["speed"].tolist() == [0.1]


@pytest.mark.parametrize("interval", [0.37, 5.0])
def test_fixed_speeds_reproduce_simulate(interval: float) -> None:
    sc = scenario_from_dict(DOC)
    env = PersistentMonitoringEnv(sc, decision_interval=interval, horizon=150.0)
    env.reset()
    while env.agents:
        env.step({"a": np.array([0.8]), "b": np.array([0.45])})
    ref = simulate(sc, {"a": SpeedProfile.constant(16.0, 0.8),
                        "b": SpeedProfile.constant(8.0, 0.45)}, 150.0)
    assert abs(env.peak_field - ref.peak_field) <= 1e-9
    np.testing.assert_allclose(env.field, ref.final_field, rtol=0, atol=1e-9)


def test_piecewise_speed_limits_are_followed_exactly() -> None:
    # Robot "a" may drive at most 0.5 m/s on [4, 8) m: asking for 1 m/s gives the profile
    # (1, 0.5, 1) m/s on [0, 4), [4, 8), [8, 16), which simulate follows exactly.
    doc = copy.deepcopy(DOC)
    doc["robots"][0]["speed"] = {"min": 0.1, "max": 1.0,
                                 "overrides": [{"from": 4.0, "to": 8.0, "max": 0.5}]}
    sc = scenario_from_dict(doc)
    env = PersistentMonitoringEnv(sc, decision_interval=3.0, horizon=100.0)
    env.reset()
    while env.agents:
        env.step({"a": np.array([1.0]), "b": np.array([1.0])})
    prof = SpeedProfile([0.0, 4.0, 8.0, 16.0], [1.0, 0.5, 1.0])
    ref = simulate(sc, {"a": prof, "b": SpeedProfile.constant(8.0, 1.0)}, 100.0)
    assert abs(env.peak_field - ref.peak_field) <= 1e-9
    np.testing.assert_allclose(env.field, ref.final_field, rtol=0, atol=1e-9)


def test_lp_policy_reproduces_simulate_peak() -> None:
    sc = scenario_from_dict(DOC)
    sol = solve(sc)
    pol = lp_policy(sol)
    env = PersistentMonitoringEnv(sc, decision_interval=4.0, horizon=300.0,
                                  decision_points=pol.decision_points)
    obs, _ = env.reset()
    while env.agents:
        obs, *_ = env.step(pol(obs))
    ref = simulate(sc, sol, 300.0)
    assert abs(env.peak_field - ref.peak_field) <= 1e-9
    np.testing.assert_allclose(env.field, ref.final_field, rtol=0, atol=1e-9)
    # Without the decision points the policy's speed would be held across cell boundaries:
    # a different (worse-informed) run, which is why lp_policy names its decision points.
    env2 = PersistentMonitoringEnv(sc, decision_interval=4.0, horizon=300.0)
    obs, _ = env2.reset()
    while env2.agents:
        obs, *_ = env2.step(pol(obs))
    assert abs(env2.peak_field - ref.peak_field) > 1e-6


def test_parallel_api_test_passes() -> None:
    env = PersistentMonitoringEnv(scenario_from_dict(DOC), decision_interval=1.0,
                                  horizon=30.0, random_production=2.0, seed=3)
    parallel_api_test(env, num_cycles=100)


def test_parallel_seed_test_passes() -> None:
    # PettingZoo's own determinism check: two envs reset with the same seed and driven by
    # the same seeded action samples give identical observations, rewards and infos.
    sc = scenario_from_dict(DOC)
    parallel_seed_test(lambda: PersistentMonitoringEnv(
        sc, decision_interval=1.0, horizon=20.0, random_production=2.0), num_cycles=30)


def test_gymnasium_check_env_passes() -> None:
    env = SingleRobotEnv(scenario_from_dict(DOC), "b", decision_interval=1.0, horizon=30.0,
                         random_production=2.0)
    check_env(env, skip_render_check=True)  # warnings are errors here: none is raised
    # The unit action drives v_min + a (v_max - v_min): a = 0.5 on [0.1, 1] is 0.55 m/s.
    env.reset(seed=0)
    obs, *_ = env.step(np.array([0.5]))
    assert obs["speed"].tolist() == pytest.approx([0.55])
    assert env.peak_field >= 0.0


@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space:UserWarning")
def test_gymnasium_check_env_passes_with_speeds_in_metres_per_second() -> None:
    # The only remark of the checker on a speed action space is its normalisation advice.
    env = SingleRobotEnv(scenario_from_dict(ONE), action="speed", horizon=10.0)
    check_env(env, skip_render_check=True)


def test_same_seed_same_run_other_seed_other_run() -> None:
    sc = scenario_from_dict(DOC)

    def run(seed: int) -> list[float]:
        env = PersistentMonitoringEnv(sc, decision_interval=2.0, horizon=60.0,
                                      random_production=3.0)
        env.reset(seed=seed)
        rng = np.random.default_rng(0)
        out = []
        while env.agents:
            acts = {a: env.action_space(a).low + rng.random(1) * 0.9 for a in env.agents}
            _, rew, *_ = env.step(acts)
            out.append(rew["a"])
        return out

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_reward_choices_and_errors() -> None:
    sc = scenario_from_dict(ONE)
    seen = []
    env = PersistentMonitoringEnv(sc, decision_interval=2.0, horizon=2.0,
                                  reward=lambda z, pk, dt: seen.append(dt) or 7.0)
    env.reset()
    _, rew, *_ = env.step({"r": np.array([1.0])})
    assert rew == {"r": 7.0}
    assert seen == [2.0]
    # "mean": minus the mean field at the step's end; after 1 s from s = 0 at 1 m/s the
    # point (entry at 1.5 m) has filled for 1 s: Z = 0.1.
    env = PersistentMonitoringEnv(sc, decision_interval=1.0, horizon=2.0, reward="mean")
    env.reset()
    _, rew, *_ = env.step({"r": np.array([1.0])})
    assert rew["r"] == pytest.approx(-0.1)
    with pytest.raises(InputError, match="reward must be one of"):
        PersistentMonitoringEnv(sc, reward="peak")
    with pytest.raises(InputError, match="decision_interval must be a time > 0"):
        PersistentMonitoringEnv(sc, decision_interval=0.0)
    with pytest.raises(InputError, match="decision_points names robot 'x'"):
        PersistentMonitoringEnv(sc, decision_points={"x": [0.0]})


def test_example_prints_both_scores() -> None:
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).parents[2] / "examples" / "rl_random_vs_lp.py"
    out = subprocess.run([sys.executable, str(script), "--horizon", "60"], capture_output=True,
                         text=True, check=True, timeout=120)
    lines = out.stdout.splitlines()
    assert lines[0].strip().startswith("random: peak field")
    assert lines[1].strip().startswith("lp: peak field")
    # The LP policy's peak is that of simulate under the supervisor (6 decimals).
    assert lines[1].split()[3] == lines[2].split("peak field ")[1].split()[0]


TWO_LOOPS = Path(__file__).parents[2] / "examples" / "sweeps" / "scenarios" / "two_loops.yaml"


@pytest.mark.parametrize("interval", [0.7, 6.0])
def test_online_supervisor_reproduces_supervise_at_fixed_speeds(interval: float) -> None:
    # Two circles crossing twice: the env's online stop-and-go must wait exactly where and
    # as long as the whole-run supervisor (persimon.avoidance.supervise) does.
    from persimon.env import supervise_instant as supervise
    from persimon.scenario import load_scenario

    sc = load_scenario(TWO_LOOPS)
    speeds = {"a": 0.9, "b": 0.7}
    env = PersistentMonitoringEnv(sc, decision_interval=interval, horizon=400.0)
    env.reset()
    waited = 0.0
    while env.agents:
        *_, infos = env.step({n: np.array([v]) for n, v in speeds.items()})
        waited = max(waited, *(i["wait_time"] for i in infos.values()))
    run = supervise(sc, {r.name: SpeedProfile.constant(r.length, speeds[r.name])
                         for r in sc.robots}, 400.0)
    ref = simulate(sc, run.trajectories, 400.0)
    assert sum(run.stop_time(n) for n in speeds) > 1.0  # the robots really wait
    for name, tr in zip(sc.names, env.trajectories(), strict=True):
        t = np.linspace(0.0, 400.0, 4001)
        np.testing.assert_allclose(tr.position(t), run.trajectories[name].position(t),
                                   rtol=0, atol=1e-9)
    assert abs(env.peak_field - ref.peak_field) <= 1e-9
    np.testing.assert_allclose(env.field, ref.final_field, rtol=0, atol=1e-9)


def test_lp_policy_under_the_supervisor_reproduces_supervised_simulate() -> None:
    from persimon.env import supervise_instant as supervise
    from persimon.scenario import load_scenario

    sc = load_scenario(TWO_LOOPS)
    sol = solve(sc)
    pol = lp_policy(sol)
    env = PersistentMonitoringEnv(sc, decision_interval=3.0, horizon=300.0,
                                  decision_points=pol.decision_points)
    obs, _ = env.reset()
    while env.agents:
        obs, *_ = env.step(pol(obs))
    run = supervise(sc, {r.name: r.profile for r in sol.robots}, 300.0)
    ref = simulate(sc, run.trajectories, 300.0)
    assert sum(run.stop_time(n) for n in sc.names) > 0
    assert abs(env.peak_field - ref.peak_field) <= 1e-9
