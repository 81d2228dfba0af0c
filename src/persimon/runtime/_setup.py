"""Shared set-up of a run: the zone table with the tracking margin, default endpoints."""

from __future__ import annotations

import dataclasses
import socket
from typing import Any

from persimon.errors import InputError

__all__ = [
    "DEFAULT_BASE_PORT",
    "DEFAULT_TRACKING_MARGIN",
    "check_starts",
    "default_endpoints",
    "free_base_port",
    "make_agent",
    "robot_index",
    "runtime_zones",
]

#: First loopback port of a run: robot ``i`` listens on ``base + i``, the monitor on
#: ``base + n``, operator commands on ``base + n + 1``.
DEFAULT_BASE_PORT = 7447

#: Stated bound (m) on the tracking error of every robot with the default gains at the
#: scenario speeds; the safety distance of the runtime zones is inflated by twice this
#: (both robots of a pair may be off their reference). Checked by tests/runtime/test_tracking.
DEFAULT_TRACKING_MARGIN = 0.05


def runtime_zones(scenario: Any, tracking_margin: float = DEFAULT_TRACKING_MARGIN) -> Any:
    """Zones of ``scenario`` with the safety distance inflated by ``2 · tracking_margin``.

    A robot may be up to ``tracking_margin`` metres away from its reference (the point the
    zone protocol reasons about), so two robots whose references respect the clearance
    ``body + body + safety + 2 · margin`` respect ``body + body + safety`` in reality.
    """
    from persimon.avoidance import find_zones

    if not tracking_margin >= 0:
        msg = f"tracking margin must be >= 0 m (got {tracking_margin})"
        raise InputError(msg)
    av = scenario.avoidance
    inflated = dataclasses.replace(
        av, safety_distance=float(av.safety_distance) + 2.0 * float(tracking_margin))
    return find_zones(dataclasses.replace(scenario, avoidance=inflated))


def check_starts(scenario: Any, zones: Any) -> None:
    """Refuse two robots that start inside the same zone (no protocol can separate them).

    Raises
    ------
    InputError
        Naming the zone, the robots and their start arc lengths.
    """
    for z in zones:
        inside = []
        for m in z.members:
            r = next(r for r in scenario.robots if r.name == m.name)
            L = float(r.path.length)
            if (float(r.start) - m.entry) % L < m.exit - m.entry:
                inside.append(f"{m.name} (start {float(r.start):g} m, zone [{m.entry:.3g}, "
                              f"{m.exit:.3g}] m)")
        if len(inside) > 1:
            msg = (f"robots {', '.join(inside)} all start inside collision zone {z.id}; "
                   f"move their start positions so that at most one starts in each zone")
            raise InputError(msg)


def robot_index(scenario: Any, name: str) -> int:
    """Index of robot ``name`` in the scenario (InputError naming the choices otherwise)."""
    names = [r.name for r in scenario.robots]
    if name not in names:
        msg = f"--robot {name!r} is not a robot of the scenario (robots: {', '.join(names)})"
        raise InputError(msg)
    return names.index(name)


def default_endpoints(base_port: int, index: int, n_robots: int,
                      host: str = "127.0.0.1") -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Listen and connect endpoints of process ``index`` (robots ``0..n-1``, monitor ``n``).

    Every process listens on ``base + index`` and connects to every other process of the
    run (the monitor and the operator port included), a full mesh on ``host``.

    Examples
    --------
    >>> default_endpoints(7000, 1, 2)
    (('tcp/127.0.0.1:7001',), ('tcp/127.0.0.1:7000', 'tcp/127.0.0.1:7002'))
    """
    listen = (f"tcp/{host}:{base_port + index}",)
    connect = tuple(f"tcp/{host}:{base_port + k}" for k in range(n_robots + 1) if k != index)
    return listen, connect


def free_base_port(count: int, start: int = 20000, stop: int = 60000) -> int:
    """A base port with ``count`` consecutive free loopback TCP ports (for tests and runs)."""
    import random

    rng = random.Random()
    for _ in range(200):
        base = rng.randrange(start, stop - count)
        socks: list[socket.socket] = []
        try:
            for k in range(count):
                s = socket.socket()
                socks.append(s)
                s.bind(("127.0.0.1", base + k))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    msg = f"no {count} consecutive free loopback ports found in [{start}, {stop})"
    raise InputError(msg)


def make_agent(scenario_path: str, solution_path: str, robot: str, config: Any, *,
               zones_path: str | None = None, start: float | None = None,
               tracking_margin: float = DEFAULT_TRACKING_MARGIN,
               base_port: int = DEFAULT_BASE_PORT, deceleration: float | None = None) -> Any:
    """Build the :class:`~persimon.runtime.Agent` of ``robot`` from files.

    The agent gets its own path, its own profile and the zone table (read from
    ``zones_path``, or computed with :func:`runtime_zones`), nothing else about the team.
    Without endpoints in ``config``, the default loopback mesh of :func:`default_endpoints`.
    """

    from persimon.avoidance import zones_from_json
    from persimon.controllers import load_solution
    from persimon.runtime._agent import Agent
    from persimon.scenario import load_scenario

    scenario = load_scenario(scenario_path)
    i = robot_index(scenario, robot)
    solution = load_solution(solution_path, scenario)
    if zones_path is not None:
        try:
            from persimon._io import read_input_text

            text = read_input_text(zones_path, "--zones file")
        except (OSError, UnicodeDecodeError, ValueError) as e:
            msg = (f"--zones file {zones_path} cannot be read ({e}); give the zone table "
                   "written by persimon zones -o, or omit --zones")
            raise InputError(msg) from None
        zones = zones_from_json(text)
    else:
        zones = runtime_zones(scenario, tracking_margin)
    if not config.listen and not config.connect:
        listen, connect = default_endpoints(base_port, i, len(scenario.robots))
        config = dataclasses.replace(config, listen=listen, connect=connect)
    a = float(scenario.avoidance.braking_deceleration) if deceleration is None else deceleration
    config = dataclasses.replace(config, deceleration=a, tracking_margin=tracking_margin)
    r = scenario.robots[i]
    L = float(r.path.length)
    if start is not None and not 0.0 <= float(start) < L:
        msg = (f"--start must be an arc length in [0, {L:g}) m, the length of {robot}'s path "
               f"(got {start:g})")
        raise InputError(msg)
    return Agent(robot, r.path, solution.robots[i].profile, zones, config,
                 start=float(r.start) if start is None else float(start))
