"""Property: with acceleration limits, over random aisles, rings and crossings (1–3 robots,
productions from 1e-4 to 1e2, rectangular and B-spline bases), ``solve`` never returns ERROR,
and the margin it writes is that of the motion the written file describes.

The oracle is written here, independently of ``persimon.motion``: from the written cell
breakpoints, speeds and limits (one ``a`` and one ``d`` per robot here) the drivable speed is
the largest one below every cell's cap whose square rises no faster than ``2a`` forward and
falls no faster than ``2d``, i.e. on one lap of the periodic path

    v(s)² = min_j min(v_j² [s in cell j],  v_j² + 2a ((s − b_{j+1}) mod L),
                      v_j² + 2d ((b_j − s) mod L)),

sampled on a grid of 200,000 points per lap; time is the cumulative trapezoid of ``1/v``, and
``τ(q)`` the time over the exact coverage arcs (linear interpolation of the cumulative time,
``test_property_solve.margin_from_times``).
The grid's error is of order ``(L/200000)²`` in the curvature of ``1/v`` and one grid step at
each kink, 1e-5 of the margin's scale at most here (tolerance below).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from .test_property_solve import _loops, _points, margin_from_times, scenario_doc, solved_file

GRID = 200_000


def _drivable_speed(b: np.ndarray, v: np.ndarray, a: float, d: float, s: np.ndarray
                    ) -> np.ndarray:
    L = float(b[-1])
    v2 = np.full(s.size, np.inf)
    for j in range(v.size):
        inside = (s >= b[j]) & (s < b[j + 1])
        cap = np.where(inside, v[j] ** 2, np.inf)
        cap = np.minimum(cap, v[j] ** 2 + 2 * a * np.mod(s - b[j + 1], L))
        cap = np.minimum(cap, v[j] ** 2 + 2 * d * np.mod(b[j] - s, L))
        v2 = np.minimum(v2, cap)
    return np.sqrt(v2)


def _oracle_margin(scenario: object, written: dict[str, object], a: list[float],
                   d: list[float]) -> float:
    laps = []
    for k, ws in enumerate(written["robots"]):  # type: ignore[arg-type]
        b = np.asarray(ws["breakpoints"], dtype=float)  # type: ignore[index]
        v = np.asarray(ws["speed"], dtype=float)  # type: ignore[index]
        s = np.linspace(0.0, float(b[-1]), GRID + 1)
        w = 1.0 / _drivable_speed(b, v, a[k], d[k], s)
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(s))))
        T = float(cum[-1])
        assert abs(T - float(ws["period"])) <= 1e-6 * T  # type: ignore[index, arg-type]
        laps.append((s, cum))
    return margin_from_times(scenario, laps)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from(["aisle", "ring", "crossing"]),
    n=st.integers(1, 3),
    basis=st.sampled_from(["rectangular", "bspline"]),
    log_p=st.floats(-4.0, 2.0),
    log_ratio=st.floats(0.5, 2.5),
    log_a=st.floats(-1.3, 0.5),
)
def test_drivable_margins_reverify_from_the_written_file(
    tmp_path_factory: object, seed: int, kind: str, n: int, basis: str, log_p: float,
    log_ratio: float, log_a: float,
) -> None:
    rng = np.random.default_rng(seed)
    loops = _loops(kind, n, rng)
    xy = _points(loops, int(rng.integers(8, 40)), rng)
    p_scale = 10.0**log_p
    spec: dict[str, object] = {"kind": basis, "count": int(rng.integers(6, 16))}
    if basis == "bspline":
        spec["degree"] = int(rng.integers(1, 4))
    acc = [float(10.0**log_a * rng.uniform(1.0, 2.0)) for _ in loops]
    dec = [float(10.0**log_a * rng.uniform(1.0, 2.0)) for _ in loops]
    doc = scenario_doc(rng, loops, xy, p_scale, log_ratio, spec,
                       [{"max_accel": acc[k], "max_decel": dec[k]} for k in range(len(loops))])
    solved = solved_file(doc, "margin", tmp_path_factory)
    if solved is None:
        return
    sc, written = solved
    for rs in written["robots"]:  # the limits reach the file
        assert rs["peak_accel"] <= max(acc) * (1 + 1e-9)
        assert rs["peak_decel"] <= max(dec) * (1 + 1e-9)
    oracle = _oracle_margin(sc, written, acc, dec)
    scale = p_scale * (1.0 + n * 10.0**log_ratio * 3.0)
    assert abs(written["stability_margin"] - oracle) <= 1e-5 * scale
    assert oracle > 0
