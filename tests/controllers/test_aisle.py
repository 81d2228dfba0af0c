"""The aisle case of issue 10: no false verification failures, exit 3 exactly when B* <= 0.

Two parallel aisle loops 0.8 m apart (each 32 m × 1.6 m, footprint 1.2 m), ~900 grid points at
0.5 m spacing, c = 1, v in [0.1, 0.8] m/s, p = base + one Gaussian bump. Before the tolerance
was derived from HiGHS's own tolerances, every rectangular count 20–80 exited 4 with the LP
right to within its feasibility tolerance (margin recomputed 0.00523926111, LP 0.00523930419,
tolerance 7.24e-09 at count 40).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from persimon.cli import app
from persimon.controllers import Status, solve
from persimon.scenario import scenario_from_dict


def aisle(
    base: float = 0.01, amplitude: float = 0.02, gap: float = 0.8, basis: str = "rectangular"
) -> dict[str, object]:
    """Two aisle loops ``gap`` metres apart (the upper one starts ``gap`` above y = 3.1)."""
    y0 = 3.1 + gap
    return {
        "points": {
            "grid": {
                "polygon": [[0.5, 0.5], [33.5, 0.5], [33.5, y0 + 2.6], [0.5, y0 + 2.6]],
                "spacing": 0.5,
            },
            "production": {
                "base": base,
                "bumps": [{"center": [10, 3.5], "sigma": 2.0, "amplitude": amplitude}],
            },
        },
        "robots": [
            {
                "name": name,
                "path": {"waypoints": [[1, y], [33, y], [33, y + 1.6], [1, y + 1.6]]},
                "footprint": {"radius": 1.2},
                "consumption": 1.0,
                "speed": {"min": 0.1, "max": 0.8},
                "basis": {"kind": basis} if basis == "aligned" else {"kind": basis, "count": 40},
            }
            for name, y in (("a", 1.5), ("b", y0))
        ],
    }


def _run(tmp_path: Path, doc: dict[str, object], *args: str) -> tuple[int, str, Path]:
    scen = tmp_path / "aisle.json"
    scen.write_text(json.dumps(doc))
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(scen), "-o", str(out), *args])
    return res.exit_code, res.output, out


@pytest.mark.parametrize("then", ["none", "smooth"])
@pytest.mark.parametrize("count", [20, 40, 60, 80])
def test_issue_aisle_solves_for_every_rectangular_count(
    tmp_path: Path, count: int, then: str
) -> None:
    # --then none is the first LP's vertex itself: its recomputed margin is 4e-8 below the LP's
    # at count 40, which the old fixed tolerance (7e-9) refuted; later stages add their gap.
    code, text, out = _run(tmp_path, aisle(), "--count", str(count), "--then", then)
    assert code == 0, text
    written = json.loads(out.read_text())
    assert written["stability_margin"] > 0


@pytest.mark.parametrize("args", [("--basis", "aligned"), ("--avoid-collisions",)])
def test_issue_aisle_solves_aligned_and_with_avoidance(tmp_path: Path, args: tuple[str]) -> None:
    code, text, _ = _run(tmp_path, aisle(), *args)
    assert code == 0, text


@pytest.mark.parametrize(
    ("gap", "amplitude", "basis"),
    [(0.6, 0.05, "rectangular"), (1.2, 0.0, "bspline"), (0.8, 0.1, "aligned")],
)
def test_aisle_family_positive_margin_is_exit_0(
    tmp_path: Path, gap: float, amplitude: float, basis: str
) -> None:
    doc = aisle(amplitude=amplitude, gap=gap, basis=basis)
    sol = solve(scenario_from_dict(doc))
    assert sol.status is Status.OPTIMAL, sol.message
    assert sol.stability_margin > 0
    code, text, _ = _run(tmp_path, doc)
    assert code == 0, text


def test_aisle_with_too_much_production_together_is_exit_3_naming_points(
    tmp_path: Path,
) -> None:
    # p = 0.025 everywhere: every point is stable alone (slow, 0.1 m/s, on its 2.4 m of arcs,
    # fast elsewhere on the 67.2 m loop: τ/T = 24 / (24 + 64.8/0.8) = 0.229 > 0.025 + bump),
    # but at uniform speed τ/T ≈ 2.4/67.2 = 0.036 and no controller serves every point at once.
    doc = aisle(base=0.025)
    sol = solve(scenario_from_dict(doc))
    assert sol.status is Status.INFEASIBLE
    assert sol.stability_margin < 0
    assert len(sol.infeasible_points) > 0
    assert np.all(sol.slack[list(sol.infeasible_points)] <= 0)
    code, text, out = _run(tmp_path, doc)
    assert code == 3
    assert "stabilises every point at once" in text
    assert "points[" in text
    assert not out.exists()
