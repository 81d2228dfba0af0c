"""Physical stop-and-go, checked from the files ``solve`` and ``simulate`` write (issue 10 §3).

The crossing warehouse loops of ``test_drivable_supervised`` (0.5 m/s² limits): ``persimon
solve --avoid-collisions`` plans with the worst-case waiting, ``persimon simulate
--avoid-collisions`` writes the supervised trajectories. From the written JSON only:
the knot contract, continuous speed, the limits, rest exactly at stop points, the time lost
per lap against the unsupervised motion (``simulate`` without avoidance, another run) within
the planned worst case, and the clearance (re-measured on sampled poses).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from persimon.avoidance import find_zones
from persimon.cli import app
from persimon.motion import Trajectory
from persimon.scenario import load_scenario

from .test_drivable_supervised import _doc

LIMIT = 0.5  # m/s², both ways


def _cli(*args: str) -> None:
    res = CliRunner().invoke(app, list(args))
    assert res.exit_code == 0, res.output


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, dict, dict]:
    d = tmp_path_factory.mktemp("stops")
    (d / "sc.yaml").write_text(yaml.safe_dump(_doc()))
    _cli("solve", str(d / "sc.yaml"), "--avoid-collisions", "-o", str(d / "sol.json"))
    sol = json.loads((d / "sol.json").read_text())
    duration = "1200"
    _cli("simulate", str(d / "sc.yaml"), "--solution", str(d / "sol.json"), "--duration",
         duration, "--avoid-collisions", "-o", str(d / "sup.json"), "--no-progress")
    _cli("simulate", str(d / "sc.yaml"), "--solution", str(d / "sol.json"), "--duration",
         duration, "-o", str(d / "free.json"), "--no-progress")
    sup = json.loads((d / "sup.json").read_text())
    free = json.loads((d / "free.json").read_text())
    return d, sol, sup, free


def _trajectory(robot: dict, length: float) -> Trajectory:
    tr = robot["trajectory"]
    return Trajectory(tr["t"], tr["s"], length, tr["v"], tr["a"])


def test_supervised_trajectories_are_continuous_within_the_limits(written) -> None:  # type: ignore[no-untyped-def]
    _d, _sol, sup, _free = written
    stops = 0
    for robot in sup["robots"]:
        tr = robot["trajectory"]
        t, s, v, a = (np.asarray(tr[k]) for k in ("t", "s", "v", "a"))
        dt = np.diff(t)
        scale = max(1.0, float(np.max(s)))
        np.testing.assert_allclose(s[:-1] + v[:-1] * dt + a[:-1] * dt**2 / 2, s[1:],
                                   rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(v[:-1] + a[:-1] * dt, v[1:], rtol=0, atol=1e-9)
        assert np.max(np.abs(a)) <= LIMIT * (1 + 1e-9)
        assert np.min(v) >= 0.0
        stops += len(robot["stops"])
    assert stops > 10  # the crossing really makes robots stop


def test_robots_rest_only_at_their_stop_points(written) -> None:  # type: ignore[no-untyped-def]
    d, _sol, sup, _free = written
    sc = load_scenario(d / "sc.yaml")
    zones = find_zones(sc)
    rested = 0
    for robot, r in zip(sup["robots"], sc.robots, strict=True):
        L = r.path.length
        points = [z.member(r.name).stop for z in zones if r.name in z.names]
        tr = robot["trajectory"]
        t, s, v, a = (np.asarray(tr[k]) for k in ("t", "s", "v", "a"))
        rest = (v[:-1] == 0) & (a[:-1] == 0) & (np.diff(t) > 0)
        for k in np.flatnonzero(rest):
            assert s[k + 1] == s[k]
            # arrived at speed 0 (braked to rest, not an instantaneous stop) ...
            if k > 0:
                assert v[k - 1] + a[k - 1] * (t[k] - t[k - 1]) == pytest.approx(0.0, abs=1e-9)
            # ... exactly at a stop point of the zone table, recorded as a stop there
            assert min(abs((s[k] - p + L / 2) % L - L / 2) for p in points) < 1e-9
            assert any(abs(w["where_s"] - s[k]) < 1e-9 for w in robot["stops"])
            rested += 1
    assert rested > 0


def test_time_lost_per_lap_is_within_the_planned_worst_case(written) -> None:  # type: ignore[no-untyped-def]
    # Lost per lap = supervised lap time - unsupervised lap time, both measured from the
    # written trajectories between passes through the point the middle of the longest stretch
    # between stop points (outside every braking/restart stretch: each lap holds whole stops).
    d, sol, sup, free = written
    sc = load_scenario(d / "sc.yaml")
    bound = sol["waiting_per_lap"]
    zones = find_zones(sc)
    worst = 0.0
    for k, r in enumerate(sc.robots):
        L = r.path.length
        stops = np.sort([z.member(r.name).stop for z in zones if r.name in z.names])
        gaps = np.diff(np.append(stops, stops[0] + L))
        g = int(np.argmax(gaps))
        assert gaps[g] > L / 3  # the middle of the longest gap is far from every stop
        mid = (stops[g] + gaps[g] / 2) % L
        a = _trajectory(sup["robots"][k], L)
        b = _trajectory(free["robots"][k], L)
        x0 = mid + L * (1 if mid < r.start else 0)
        marks = x0 + L * np.arange(int((a.s[-1] - x0) / L) + 1)
        assert marks.size > 8
        lap_sup = np.diff(a.time_at(marks))
        lap_free = float(np.diff(b.time_at(marks[:2]))[0])
        lost = lap_sup - lap_free
        worst = max(worst, float(np.max(lost)))
        assert np.max(lost) <= bound[r.name] + 1e-6
        # and the recorded stops account for it (a stop lies within one lap window)
        total = float(a.time_at(marks[-1]) - a.time_at(marks[0])) - lap_free * (marks.size - 1)
        inside = [w["duration_s"] for w in sup["robots"][k]["stops"]
                  if marks[0] <= w["where_s"] < marks[-1]]
        assert sum(inside) == pytest.approx(total, abs=1e-6)
    assert worst > 0.5  # robots really lose time


def test_clearance_on_sampled_poses(written) -> None:  # type: ignore[no-untyped-def]
    d, _sol, sup, _free = written
    sc = load_scenario(d / "sc.yaml")
    ra, rb = sc.robots
    ta, tb = (_trajectory(sup["robots"][i], r.path.length) for i, r in enumerate(sc.robots))
    clearance = ra.body_radius + rb.body_radius + sc.avoidance.safety_distance
    t = np.linspace(0.0, min(ta.t_end, tb.t_end), 200_001)
    pa = ra.path.point_at(np.mod(ta.position(t), ra.path.length))
    pb = rb.path.point_at(np.mod(tb.position(t), rb.path.length))
    sampled = float(np.min(np.hypot(*(pa - pb).T)))
    recorded = sup["robots"][0]["min_distance"][rb.name]
    assert recorded >= clearance - 1e-9
    assert recorded <= sampled + 1e-9  # the exact minimum is never above a sampled one
