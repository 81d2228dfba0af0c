"""Zone inflation for the tracking error, start checks, endpoints."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from persimon.avoidance import braking_of, find_zones
from persimon.controllers import load_solution
from persimon.errors import InputError
from persimon.runtime import check_starts, default_endpoints, robot_motion, runtime_zones
from persimon.scenario import load_scenario

CHAIN = Path(__file__).parent / "data" / "chain.yaml"


def test_runtime_zones_contain_the_plain_zones() -> None:
    # Inflating the safety distance by 2 × margin can only lengthen every stretch.
    sc = load_scenario(CHAIN)
    plain, inflated = find_zones(sc), runtime_zones(sc, 0.05)
    assert [z.names for z in plain] == [z.names for z in inflated]
    for zp, zi in zip(plain, inflated, strict=True):
        for mp, mi in zip(zp.members, zi.members, strict=True):
            assert mi.entry < mp.entry
            assert mi.exit > mp.exit
    assert runtime_zones(sc, 0.0) == plain


def test_two_robots_starting_in_one_zone_are_refused() -> None:
    sc = load_scenario(CHAIN)
    zones = runtime_zones(sc)
    check_starts(sc, zones)  # the data file's starts are outside every zone
    robots = list(sc.robots)
    # Zone 0: a [8.28, 10.55] (past 0), b [3.57, 5.84]: put a at 9.0 and b at 4.0.
    robots[0] = dataclasses.replace(robots[0], start=9.0)
    robots[1] = dataclasses.replace(robots[1], start=4.0)
    bad = dataclasses.replace(sc, robots=tuple(robots))
    with pytest.raises(InputError, match=r"robots a \(start 9 m.*b \(start 4 m.* zone 0"):
        check_starts(bad, zones)


def test_a_robot_starting_too_close_to_a_held_zone_to_stop_is_refused() -> None:
    # b starts inside zone 0 ([3.57, 5.84]). a starts before its stop point for zone 0:
    # 0.18 m before it, nearer than its braking distance v²/(2d) (checked below from its
    # motion's speed there), it cannot rest there, so it holds the zone too: refused; 1.68 m
    # before it, it can stop and wait: accepted.
    sc = load_scenario(CHAIN)
    zones = runtime_zones(sc)
    sol = load_solution(CHAIN.with_name("chain_solution.json"), sc)
    stop = zones[0].member("a").stop
    robots = list(sc.robots)
    robots[1] = dataclasses.replace(robots[1], start=4.0)
    for s0, refused in ((stop - 0.18, True), (stop - 1.68, False)):
        robots[0] = dataclasses.replace(robots[0], start=s0)
        bad = dataclasses.replace(sc, robots=tuple(robots))
        motions = {r.name: robot_motion(bad, sol, i) for i, r in enumerate(bad.robots)}
        v = float(motions["a"].speed_at(s0))
        assert (v * v / (2 * braking_of(bad)["a"].deceleration) > stop - s0) == refused
        check_starts(bad, zones)  # without motions: only starts inside count
        if refused:
            with pytest.raises(InputError, match=r"robots a .*b .*holding collision zone 0"):
                check_starts(bad, zones, motions)
        else:
            check_starts(bad, zones, motions)


def test_default_endpoints_are_a_loopback_mesh() -> None:
    listen, connect = default_endpoints(9000, 2, 3)
    assert listen == ("tcp/127.0.0.1:9002",)
    assert connect == ("tcp/127.0.0.1:9000", "tcp/127.0.0.1:9001", "tcp/127.0.0.1:9003")


def test_make_agent_with_a_missing_zones_file_is_an_input_error(tmp_path: Path) -> None:
    # Was a FileNotFoundError traceback from `persimon agent --zones missing.json`.
    from persimon.runtime import AgentConfig, make_agent

    missing = tmp_path / "missing.json"
    with pytest.raises(InputError, match=r"--zones file .*missing\.json cannot be read"):
        make_agent(str(CHAIN), str(CHAIN.with_name("chain_solution.json")), "a",
                   AgentConfig(), zones_path=str(missing))
