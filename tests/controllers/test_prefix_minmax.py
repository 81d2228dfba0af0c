"""The minmax LP on prefix-time rows against the dense window-row LP (theory §4.2)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import persimon.controllers._objective_minmax as om
import persimon.controllers._solve as solve_mod
from persimon.controllers import ControlProblem, RobotProblem, Status, solve

from ._helpers import arcs, random_instance


def _dense(pb: ControlProblem, monkeypatch: pytest.MonkeyPatch, **kw):  # type: ignore[no-untyped-def]
    # Today's formulation: the same solve with the prefix rows switched off.
    with monkeypatch.context() as m:
        m.setattr(om, "uses_prefix", lambda *a: False)
        m.setattr(solve_mod, "uses_prefix", lambda *a: False)
        return solve(pb, objective="minmax", **kw)


@pytest.mark.parametrize("seed", range(10))
def test_prefix_minmax_equals_the_dense_window_lp(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Random aligned instances (wrap-around arcs, up to 3 arcs per point, piecewise speed
    # limits, merge tolerances leaving arc ends inside cells, --min-margin, with and without
    # row generation): the same optimal peak to 1e-9, and both verified.
    rng = np.random.default_rng(seed)
    pb = random_instance(seed, 60, 1, max_arcs=3, p_scale=0.3)
    r = dataclasses.replace(pb.robots[0], basis="aligned",
                            merge_tolerance=[0.0, 1e-6, 0.05][seed % 3])
    if seed % 2:
        L = r.length
        r = dataclasses.replace(r, limit_breakpoints=np.array([0.0, 0.4 * L, L]),
                                v_min=rng.uniform(0.1, 0.3, 2), v_max=rng.uniform(0.8, 1.5, 2),
                                max_accel=None, max_decel=None)
    pb = dataclasses.replace(pb, robots=(r,))
    kw = {"min_margin": 0.01 if seed % 4 == 3 else 0.0,
          "row_generation": bool(seed % 3 == 1)}
    want = _dense(pb, monkeypatch, **kw)
    # then="none": the prefix path (with --then, up to MAX_STAGE_CELLS cells, the dense one).
    got = solve(pb, objective="minmax", then="none", **kw)
    assert got.stats["formulation"] == "prefix"
    assert want.status is got.status
    if want.status is Status.OPTIMAL:
        assert got.lp_objective == pytest.approx(want.lp_objective, rel=1e-9, abs=1e-12)
        # The prefix path stops at the first stage: its exact peak is the optimum; the dense
        # path's later stages may move the peak up by the optimality gap (1e-6 relative).
        assert got.predicted_max_field == pytest.approx(got.lp_objective, rel=1e-9, abs=1e-12)
        assert got.predicted_max_field <= want.predicted_max_field * (1 + 1e-9) + 1e-12
        assert want.predicted_max_field <= want.lp_objective * (1 + 1e-6) + 1e-12


def test_prefix_minmax_by_hand() -> None:
    # L = 10, one point on arc [2, 5), c = 2, p = 0.5, v in [0.5, 2] (slowness [0.5, 2]).
    # Peak = p (T − τ) with τ the time on the arc (the field rises only in the gap); the
    # stability row 2τ >= 0.5 T. Fastest outside the arc: T − τ = 7/2 = 3.5, so the peak is
    # 0.5 · 3.5 = 1.75 whatever τ is, as long as τ >= T/4 = (τ + 3.5)/4, i.e. τ >= 7/6.
    a = arcs(10.0, [[(2.0, 5.0)]])
    r = RobotProblem("a", a, np.array([2.0]), np.array([0.0, 10.0]), np.array([0.5]),
                     np.array([2.0]), basis="aligned")
    sol = solve(ControlProblem(np.array([0.5]), (r,)), objective="minmax", then="none")
    assert sol.status is Status.OPTIMAL
    assert sol.stats["formulation"] == "prefix"
    assert sol.lp_objective == pytest.approx(1.75, rel=1e-12)
    assert sol.predicted_max_field == pytest.approx(1.75, rel=1e-12)


def test_infeasible_min_margin_names_the_points_as_the_dense_lp_does() -> None:
    # Same case: the best margin alone is 2·τ/T − 0.5 with τ = 6 (slowest on the arc), T =
    # 6 + 3.5: 12/9.5 − 0.5 = 0.763; --min-margin 1 cannot be met.
    a = arcs(10.0, [[(2.0, 5.0)]])
    r = RobotProblem("a", a, np.array([2.0]), np.array([0.0, 10.0]), np.array([0.5]),
                     np.array([2.0]), basis="aligned")
    sol = solve(ControlProblem(np.array([0.5]), (r,)), objective="minmax", min_margin=1.0)
    assert sol.status is Status.INFEASIBLE
    assert "--min-margin" in sol.message
    assert "0.763158" in sol.message


@pytest.mark.parametrize("seed", range(3))
def test_aligned_minmax_gets_the_stages_and_one_profile(seed: int) -> None:
    # The prefix-time minmax LP has the first stage only; with --then (default smooth) on up
    # to MAX_STAGE_CELLS cells the dense window rows run instead and carry the margin at the
    # optimal peak, smooth and the tie-break: one profile whatever HiGHS's presolve (before:
    # the first stage's vertex, no stages recorded). The peak gives away at most the gap.
    from persimon.controllers._highs import highs_options

    pb = random_instance(seed, 40, 1, max_arcs=3, p_scale=0.3)
    pb = dataclasses.replace(
        pb, robots=tuple(dataclasses.replace(r, basis="aligned") for r in pb.robots))
    sol = solve(pb, objective="minmax")
    assert sol.status is Status.OPTIMAL
    assert [s["stage"] for s in sol.stats["stages"]] == ["minmax", "margin", "smooth",
                                                        "tie-break"]
    with highs_options(presolve="off"):
        other = solve(pb, objective="minmax")
    np.testing.assert_allclose(other.robots[0].profile.speed, sol.robots[0].profile.speed,
                               rtol=0, atol=1e-9)
    first = solve(pb, objective="minmax", then="none").predicted_max_field
    assert first <= sol.predicted_max_field <= first * (1 + 1e-6) + 1e-9


def test_many_aligned_minmax_cells_skip_the_stages_and_say_so(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import persimon.controllers._prefix_stages as ps

    pb = random_instance(0, 40, 1, max_arcs=3, p_scale=0.3)
    pb = dataclasses.replace(
        pb, robots=tuple(dataclasses.replace(r, basis="aligned") for r in pb.robots))
    monkeypatch.setattr(ps, "MAX_STAGE_CELLS", 5)
    st = solve(pb, objective="minmax").stats["stages"]
    assert [s["status"] for s in st] == ["optimal", "skipped"]
    assert "cells > 5" in st[1]["message"]
