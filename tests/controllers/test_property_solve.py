"""Property: over random aisles, rings and crossings (1–4 robots, productions from 1e-6 to 1e3,
every basis), ``solve`` never returns ERROR, and every margin it writes re-verifies.

The oracle is written independently of ``persimon.controllers``: each robot's period and the
time it covers each point are integrated here from the written profile's breakpoints and
speeds (time is piecewise linear in arc length, so interpolating the cumulative time at the
breakpoints is exact) over the geometry package's exact coverage arcs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hypothesis import event, given, settings
from hypothesis import strategies as st

from persimon.controllers import Status, solve, write_solution
from persimon.scenario import scenario_from_dict

FOOT = 0.7


def _loops(kind: str, n: int, rng: np.random.Generator) -> list[list[list[float]]]:
    """Closed polylines: parallel aisles, overlapping rings, or crossing rotated aisles."""
    out = []
    for k in range(n):
        if kind == "aisle":
            y = k * (1.0 + rng.uniform(0.5, 1.5))
            w = rng.uniform(4.0, 10.0)
            out.append([[0.0, y], [w, y], [w, y + 1.0], [0.0, y + 1.0]])
        elif kind == "ring":
            cx, cy = 1.5 * np.cos(2 * np.pi * k / n), 1.5 * np.sin(2 * np.pi * k / n)
            r = rng.uniform(1.0, 2.5)
            ang = np.linspace(0, 2 * np.pi, 13)[:-1]
            out.append([[cx + r * np.cos(a), cy + r * np.sin(a)] for a in ang])
        else:  # crossing: thin rectangles through the origin at spread angles
            th = np.pi * k / n + rng.uniform(0, 0.2)
            u, v = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
            h = rng.uniform(3.0, 6.0)
            corners = [h * u - 0.5 * v, h * u + 0.5 * v, -h * u + 0.5 * v, -h * u - 0.5 * v]
            out.append([list(map(float, c)) for c in corners])
    return out


def _points(loops: list[list[list[float]]], m: int, rng: np.random.Generator) -> np.ndarray:
    """Points inside some robot's footprint: a vertex-to-vertex point plus a small offset."""
    pts = []
    for _ in range(m):
        w = np.asarray(loops[int(rng.integers(len(loops)))])
        i = int(rng.integers(len(w)))
        a, b = w[i], w[(i + 1) % len(w)]
        base = a + rng.uniform() * (b - a)
        rad, ang = 0.6 * FOOT * np.sqrt(rng.uniform()), rng.uniform(0, 2 * np.pi)
        pts.append(base + rad * np.array([np.cos(ang), np.sin(ang)]))
    return np.round(np.asarray(pts), 6)


def margin_from_times(scenario: object, laps: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """``min_q Σ_r c τ_r/T_r − p`` over the exact arcs, from each robot's cumulative travel
    time ``cum`` tabulated at arc lengths ``grid`` over one lap (``grid[-1] = L``,
    ``cum[-1] = T``), interpolated linearly in between and extended periodically."""
    arcs_all = scenario.coverage()  # type: ignore[attr-defined]
    prod = np.asarray(scenario.points.production)  # type: ignore[attr-defined]
    total = np.zeros(prod.size)
    counted = prod > 0
    for rob, arcs, (grid, cum) in zip(scenario.robots, arcs_all, laps, strict=True):  # type: ignore[attr-defined]
        T = float(cum[-1])
        L = float(grid[-1])

        def time_to(
            s: np.ndarray, cum: np.ndarray = cum, g: np.ndarray = grid, T: float = T,
            L: float = L,
        ) -> np.ndarray:
            n_laps = np.floor(s / L)
            return n_laps * T + np.interp(s - n_laps * L, g, cum)

        start, end = np.asarray(arcs.start), np.asarray(arcs.end)
        owner = np.repeat(np.arange(prod.size), np.diff(np.asarray(arcs.indptr)))
        tau = np.bincount(owner, weights=time_to(end) - time_to(start), minlength=prod.size)
        c = np.asarray(rob.consumption)
        total += c * tau / T
        counted |= (tau > 0) & (c > 0)
    return float(np.min((total - prod)[counted]))


def _oracle_margin(scenario: object, written: dict[str, object]) -> float:
    """The margin from the written breakpoints/speeds: time is piecewise linear in arc length,
    so the cumulative time at the breakpoints interpolates exactly."""
    laps = []
    for ws in written["robots"]:  # type: ignore[attr-defined]
        b = np.asarray(ws["breakpoints"], dtype=float)
        v = np.asarray(ws["speed"], dtype=float)
        laps.append((b, np.concatenate(([0.0], np.cumsum(np.diff(b) / v)))))
    return margin_from_times(scenario, laps)


def solved_file(
    doc: dict[str, object], objective: str, tmp_path_factory: object
) -> tuple[object, dict[str, object]] | None:
    """Solve the scenario ``doc`` and read back the solution file it writes.

    None where there is nothing to check: a robot covering nothing (the scenario checker
    refuses that before solve) or an infeasible instance (the only status allowed besides
    optimal). Returns the scenario and the file's JSON.
    """
    sc = scenario_from_dict(doc)
    if any(np.all(np.diff(np.asarray(a.indptr)) == 0) for a in sc.coverage()):
        return None
    sol = solve(sc, objective)
    event(f"{objective} {sol.status.value}")
    assert sol.status is not Status.ERROR, sol.message
    if sol.status is not Status.OPTIMAL:
        assert sol.status is Status.INFEASIBLE
        return None
    out = Path(str(tmp_path_factory.mktemp("s"))) / "sol.json"  # type: ignore[attr-defined]
    write_solution(sol, out)
    return sc, json.loads(out.read_text())


def scenario_doc(
    rng: np.random.Generator, loops: list[list[list[float]]], xy: np.ndarray, p_scale: float,
    log_ratio: float, spec: dict[str, object], speed_extra: list[dict[str, float]] | None = None,
) -> dict[str, object]:
    """The random scenario both property tests solve: productions, then per robot its
    consumption and speed limits, drawn from ``rng`` in that order; ``speed_extra[k]`` adds to
    robot ``k``'s speed block."""
    return {
        "points": {
            "xy": xy.tolist(),
            "production": (p_scale * rng.uniform(0.2, 1.0, len(xy))).tolist(),
        },
        "robots": [
            {
                "name": f"r{k}",
                "path": {"waypoints": w},
                "footprint": {"radius": FOOT},
                "consumption": float(p_scale * 10.0**log_ratio * rng.uniform(1.0, 3.0)),
                "speed": {
                    "min": float(rng.uniform(0.05, 0.3)),
                    "max": float(rng.uniform(0.5, 1.5)),
                    **(speed_extra[k] if speed_extra else {}),
                },
                "basis": spec,
            }
            for k, w in enumerate(loops)
        ],
    }


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from(["aisle", "ring", "crossing"]),
    n=st.integers(1, 4),
    basis=st.sampled_from(["rectangular", "aligned", "bspline"]),
    log_p=st.floats(-6.0, 3.0),
    log_ratio=st.floats(0.5, 3.0),
    objective=st.sampled_from(["margin", "minmax"]),
)
def test_solve_never_errs_and_written_margins_reverify(
    tmp_path_factory: object,
    seed: int,
    kind: str,
    n: int,
    basis: str,
    log_p: float,
    log_ratio: float,
    objective: str,
) -> None:
    rng = np.random.default_rng(seed)
    loops = _loops(kind, n, rng)
    xy = _points(loops, int(rng.integers(8, 60)), rng)
    p_scale = 10.0**log_p
    spec: dict[str, object] = {"kind": basis}
    if basis != "aligned":
        spec["count"] = int(rng.integers(6, 20))
    if basis == "bspline":
        spec["degree"] = int(rng.integers(1, 4))
    doc = scenario_doc(rng, loops, xy, p_scale, log_ratio, spec)
    obj = objective if n == 1 else "margin"
    solved = solved_file(doc, obj, tmp_path_factory)
    if solved is None:
        return
    sc, written = solved
    oracle = _oracle_margin(sc, written)
    scale = p_scale * (1.0 + n * 10.0**log_ratio * 3.0)
    assert abs(written["stability_margin"] - oracle) <= 1e-9 * scale
    if obj == "margin":
        assert oracle > 0
