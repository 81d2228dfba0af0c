"""Shared set-up of a run: the zone table with the tracking margin, default endpoints."""

from __future__ import annotations

import dataclasses
import socket
from typing import Any

import numpy as np

from persimon.errors import InputError

__all__ = [
    "DEFAULT_BASE_PORT",
    "DEFAULT_TRACKING_MARGIN",
    "check_starts",
    "default_endpoints",
    "free_base_port",
    "make_agent",
    "request_lead_times",
    "robot_index",
    "robot_motion",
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


def robot_motion(scenario: Any, solution: Any, index: int) -> Any:
    """The motion robot ``index`` drives: a :class:`~persimon.motion.DrivableProfile`.

    The solution's drivable motion where it carries acceleration limits; otherwise the
    solution's cell profile with ramps at the robot's stop-and-go limits
    (:func:`~persimon.avoidance.braking_of`): a robot cannot jump from one speed to another,
    and the tracker would absorb every jump as a velocity step. The same object is given to
    the central supervisor and to ``Trajectory.from_profile`` when runs are compared.
    """
    from persimon.avoidance import braking_of
    from persimon.motion import DrivableProfile, SpeedProfile

    rs = solution.robots[index]
    motion = getattr(rs, "motion", None)
    if motion is not None and getattr(motion, "limited", False):
        return motion
    r = scenario.robots[index]
    L = float(r.path.length)
    prof = rs.profile
    # The solution file rounds the last breakpoint; the path's length is the truth.
    bp, v = np.append(prof.breakpoints[:-1], L), np.asarray(prof.speed)
    # Neighbouring cells of equal speed (to the LP's relative tolerance, 1e-9) are one cell;
    # merged, they give the envelope no zero-length ramp at their common boundary.
    keep = np.concatenate(([True], ~np.isclose(v[1:], v[:-1], rtol=1e-9, atol=0.0)))
    prof = SpeedProfile(np.append(bp[:-1][keep], L), v[keep])
    b = braking_of(scenario)[r.name]
    return DrivableProfile(prof, max_accel=b.acceleration, max_decel=b.deceleration)


def request_lead_times(zones: Any, motions: Any, braking: Any, lead_s: float
                       ) -> dict[str, float]:
    """Per robot, the longest time (simulated s) its request can precede its braking point.

    The agent asks at the first arc length ``s`` with ``s >= stop − (v(s)²/(2d) + v(s) ℓ)``
    (``ℓ`` = request lead × speedup, ``v`` the planned speed at ``s``); the braking point is
    ``stop − v_stop²/(2d)``. The time between them along the plan, found on a 1 mm grid
    (rounded up by one grid step at the slowest speed), is the allowance the FCFS bound
    needs for the order of requests (``zone_waiting_bounds(request_leads=...)``).
    """
    from persimon.avoidance import brake_stretches

    out: dict[str, float] = {}
    stretches = brake_stretches(zones, motions, braking)
    for (_zid, name), (dist, _v) in stretches.items():
        m = motions[name]
        z = next(z for z in zones if z.id == _zid)
        stop = z.member(name).stop
        q = stop - dist
        d = braking[name].deceleration
        vmax = float(np.max(m.speed_at(np.linspace(0.0, m.length, 2001))))
        span = vmax * vmax / (2 * d) + vmax * lead_s + 1e-3
        s = np.arange(stop - span, q, 1e-3)
        v = m.speed_at(np.mod(s, m.length))
        ok = s >= stop - (v * v / (2 * d) + v * lead_s)
        s_req = float(s[np.argmax(ok)]) if ok.any() else q
        tq = float(m.time_to(np.mod(q, m.length) + m.length))
        tr = float(m.time_to(np.mod(s_req, m.length) + m.length))
        lap = m.period if tr > tq else 0.0
        vmin = float(np.min(v)) if v.size else 1.0
        lam = max(0.0, tq - tr + lap) + 1e-3 / vmin
        out[name] = max(out.get(name, 0.0), lam)
    return out


def check_starts(scenario: Any, zones: Any, motions: Any = None) -> None:
    """Refuse two robots that start holding the same zone (no protocol can separate them).

    A robot holds a zone at the start if it starts inside it or, moving (``motions``: the
    motion each robot drives, :func:`robot_motion`), past its braking point: it cannot come
    to rest at the stop point at its braking limit (:func:`~persimon.avoidance.braking_of`).

    Raises
    ------
    InputError
        Naming the zone, the robots and their start arc lengths.
    """
    brk = None
    if motions is not None:
        from persimon.avoidance import braking_of

        brk = braking_of(scenario)
    for z in zones:
        inside = []
        for m in z.members:
            r = next(r for r in scenario.robots if r.name == m.name)
            L = float(r.path.length)
            s0 = float(r.start)
            where = (s0 - m.entry) % L
            holds = where < m.exit - m.entry
            if not holds and motions is not None and brk is not None:
                # Forward distances to the stop point and to the entry: past the stop point
                # (the next stop point lies beyond the entry), or nearer to it than its
                # braking distance.
                to_stop, to_entry = (m.stop - s0) % L, (m.entry - s0) % L
                v = float(motions[m.name].speed_at(s0 % L))
                holds = (to_stop > to_entry
                         or v * v / (2.0 * brk[m.name].deceleration) > to_stop + 1e-9)
            if holds:
                inside.append(f"{m.name} (start {s0:g} m, zone [{m.entry:.3g}, "
                              f"{m.exit:.3g}] m)")
        if len(inside) > 1:
            msg = (f"robots {', '.join(inside)} all start holding collision zone {z.id} "
                   f"(inside it, or too close to it to stop at their braking limit); move "
                   f"their start positions so that at most one starts holding each zone")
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
               base_port: int = DEFAULT_BASE_PORT, deceleration: float | None = None,
               pose: tuple[float, ...] | None = None) -> Any:
    """Build the :class:`~persimon.runtime.Agent` of ``robot`` from files.

    The agent gets its own path, its own profile and the zone table (read from
    ``zones_path``, or computed with :func:`runtime_zones`), nothing else about the team.
    Without endpoints in ``config``, the default loopback mesh of :func:`default_endpoints`.
    With ``pose`` ``(x, y[, s])`` (m; ``s`` the last unwrapped arc length known, to keep
    the lap count), the robot re-localises: it starts at rest at the
    projection of that position onto its path (a restart after a crash).
    """

    from persimon.avoidance import zones_from_json
    from persimon.controllers import load_solution, with_solution_starts
    from persimon.runtime._agent import Agent
    from persimon.scenario import load_scenario

    scenario = load_scenario(scenario_path)
    i = robot_index(scenario, robot)
    solution = load_solution(solution_path, scenario)
    # A synchronised plan's phases are part of the plan: start where it says (theory §12).
    scenario = with_solution_starts(scenario, solution)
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
    from persimon.avoidance import braking_of

    brk = braking_of(scenario)[robot]
    d = brk.deceleration if deceleration is None else deceleration
    config = dataclasses.replace(config, deceleration=d, acceleration=brk.acceleration,
                                 tracking_margin=tracking_margin)
    r = scenario.robots[i]
    L = float(r.path.length)
    if start is not None and not 0.0 <= float(start) < L:
        msg = (f"--start must be an arc length in [0, {L:g}) m, the length of {robot}'s path "
               f"(got {start:g})")
        raise InputError(msg)
    at_rest = False
    if pose is not None:
        # Re-localise: where the robot really is, projected onto its path; it starts at rest.
        from persimon.motion import project_onto_path

        start = float(project_onto_path(r.path, np.asarray([pose[:2]]))[0])
        if len(pose) > 2:
            # Unwrapped near the last arc length known (laps go on from the true position).
            start += L * round((float(pose[2]) - start) / L)
        at_rest = True
    return Agent(robot, r.path, robot_motion(scenario, solution, i), zones, config,
                 start=float(r.start) if start is None else float(start), at_rest=at_rest,
                 model=getattr(r, "model", None))
