"""``plan_paths`` and ``persimon plan-paths``: partition, tours, coverage, margin, CLI."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from persimon.cli import app
from persimon.planning import balanced_partition, lanes_tour, plan_paths, tsp_order
from persimon.planning._tours import _two_opt


def _grid(w: float, h: float, step: float) -> np.ndarray:
    xs, ys = np.meshgrid(np.arange(step / 2, w, step), np.arange(step / 2, h, step))
    return np.column_stack([xs.ravel(), ys.ravel()])


def _distance_to_loop(q: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Distance of each point to the closed polyline W (independent of the geometry code)."""
    A, B = W, np.roll(W, -1, axis=0)
    AB = B - A
    t = np.einsum("qkd,kd->qk", q[:, None, :] - A[None], AB) / np.maximum(
        np.einsum("kd,kd->k", AB, AB), 1e-300
    )
    P = A[None] + np.clip(t, 0, 1)[..., None] * AB[None]
    return np.asarray(np.min(np.linalg.norm(q[:, None, :] - P, axis=2), axis=1))


SMALL: dict[str, Any] = {
    "points": {
        "grid": {"rectangle": [0.0, 0.0, 6.0, 4.0], "spacing": 0.5},
        "production": {"base": 0.01, "bumps": [{"center": [1.5, 3.0], "sigma": 0.5,
                                                "amplitude": 0.1}]},
    },
    "robots": [{
        "name": "bot",
        "footprint": {"radius": 0.7},
        "consumption": 2.0,
        "speed": {"min": 0.05, "max": 1.0},
        "basis": {"kind": "rectangular", "count": 30},
    }],
}


def test_partition_meets_its_shares() -> None:
    xy = _grid(10, 8, 0.4)
    part = balanced_partition(xy, np.ones(len(xy)), [0.2, 0.3, 0.5], seed=1)
    got = np.bincount(part, minlength=3) / len(xy)
    np.testing.assert_allclose(got, [0.2, 0.3, 0.5], atol=0.03)
    again = balanced_partition(xy, np.ones(len(xy)), [0.2, 0.3, 0.5], seed=1)
    np.testing.assert_array_equal(part, again)  # same seed, same partition


def test_lanes_cover_a_rectangle_and_close_without_a_long_leg() -> None:
    xy = _grid(6, 3, 0.25)
    rho = 0.6
    W = lanes_tour(xy, 1.5 * rho)
    assert np.all(_distance_to_loop(xy, W) <= rho)
    legs = np.linalg.norm(np.roll(W, -1, axis=0) - W, axis=1)
    # Lanes run along x (the long side, 5.75 m between the outer points); every other leg
    # joins neighbouring lanes or closes the loop between the first two, < 2 spacings.
    assert legs.max() <= 5.75 + 1e-9
    assert np.sort(legs)[: len(legs) // 2].max() < 2 * 1.5 * rho


def test_tsp_on_convex_points_is_the_polygon() -> None:
    """For points in convex position the shortest tour is their convex order."""
    rng = np.random.default_rng(3)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 30))
    P = np.column_stack([np.cos(ang), 1.5 * np.sin(ang)])
    shuffle = rng.permutation(30)
    best = float(np.sum(np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)))
    Q = P[shuffle]
    D = np.linalg.norm(Q[:, None] - Q[None], axis=2)
    for order in (tsp_order(Q), _two_opt(D, list(range(30)))):
        assert sorted(order) == list(range(30))
        T = Q[order]
        length = float(np.sum(np.linalg.norm(np.roll(T, -1, axis=0) - T, axis=1)))
        assert length == pytest.approx(best, rel=1e-9)


@pytest.mark.parametrize("style", ["loop", "lanes"])
def test_plan_covers_every_point_and_reports_the_solved_margin(style: str) -> None:
    from persimon.controllers import solve
    from persimon.scenario import scenario_from_dict

    res = plan_paths(SMALL, 2, style=style, seed=0)
    sc = scenario_from_dict(res.document)
    xy = np.asarray(sc.points.xy)
    for k, robot in enumerate(sc.robots):
        assert robot.name == ("bot" if k == 0 else "bot-2")
    d = np.min([_distance_to_loop(xy, np.asarray(r.path.vertices)) for r in sc.robots], axis=0)
    assert np.all(d <= 0.7 + 1e-9)
    assert res.margin == pytest.approx(float(solve(sc).stability_margin), rel=1e-9, abs=1e-12)
    assert res.margin > 0


def test_improvement_never_lowers_the_margin() -> None:
    res = plan_paths(SMALL, 1, style="lanes", improve=4)
    assert len(res.history) - 1 <= 4
    assert all(b > a for a, b in zip(res.history, res.history[1:], strict=False))
    assert res.margin == res.history[-1] >= res.history[0]


def test_lateral_acceleration_gives_a_spline() -> None:
    doc = json.loads(json.dumps(SMALL))
    doc["robots"][0]["speed"]["lateral_acceleration"] = 2.0
    res = plan_paths(doc, 1, style="loop")
    path = res.document["robots"][0]["path"]
    assert "spline" in path
    assert np.max(res.scenario.robots[0].speed.v_max) <= 1.0


def test_cli_writes_a_complete_scenario(tmp_path: Path) -> None:
    from persimon.controllers import solve
    from persimon.scenario import load_scenario

    src = tmp_path / "open.yaml"
    src.write_text(yaml.safe_dump(SMALL))
    out = tmp_path / "planned.yaml"
    res = CliRunner().invoke(app, ["plan-paths", str(src), "--robots", "2", "-o", str(out),
                                   "--style", "lanes", "--seed", "3"])
    assert res.exit_code == 0, res.output
    sc = load_scenario(out)
    margin = float(solve(sc).stability_margin)
    assert f"stability margin {margin:.6g}" in res.output
    check = CliRunner().invoke(app, ["check", str(out)])
    assert "coverage" in check.output
    assert "never covered" not in check.output


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--robots", "0"], "--robots must be an integer >= 1"),
        (["--robots", "1", "--style", "spiral"], "--style must be one of loop, lanes"),
    ],
)
def test_cli_bad_input_exits_2_and_writes_nothing(
    tmp_path: Path, args: list[str], needle: str
) -> None:
    src = tmp_path / "open.yaml"
    src.write_text(yaml.safe_dump(SMALL))
    out = tmp_path / "planned.yaml"
    res = CliRunner().invoke(app, ["plan-paths", str(src), "-o", str(out), *args])
    assert res.exit_code == 2
    assert needle in res.output
    assert not out.exists()


def test_cli_refuses_speed_overrides(tmp_path: Path) -> None:
    doc = json.loads(json.dumps(SMALL))
    doc["robots"][0]["speed"]["overrides"] = [{"from": 0.0, "to": 1.0, "max": 0.5}]
    src = tmp_path / "o.yaml"
    src.write_text(yaml.safe_dump(doc))
    res = CliRunner().invoke(app, ["plan-paths", str(src), "-n", "1", "-o",
                                   str(tmp_path / "p.yaml")])
    assert res.exit_code == 2
    assert "robots[0].speed.overrides" in res.output
