"""``persimon solve``: exit codes, messages, outputs, and nothing written on error."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from persimon.cli import app

ONE_ROBOT = """
points:
  xy: [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [2, 0.9], [2, -0.9]]
  production: 0.1
robots:
  - name: r1
    path: {waypoints: [[-1, -0.5], [5, -0.5], [5, 0.5], [-1, 0.5]]}
    footprint: {radius: 0.8}
    consumption: 2.0
    speed: {min: 0.1, max: 1.0}
    basis: {kind: rectangular, count: 40}
"""

TWO_ROBOTS = (
    ONE_ROBOT
    + """
  - name: r2
    path: {waypoints: [[2, -2.2], [3.2, 0], [2, 2.2], [0.8, 0]]}
    footprint: {radius: 0.8}
    consumption: 1.5
    speed: {min: 0.2, max: 0.8}
    basis: {kind: aligned}
"""
)


def _scenario(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "sc.yaml"
    f.write_text(text)
    return f


def test_margin_writes_the_solution_and_prints_the_table(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, TWO_ROBOTS)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(
        app, ["solve", str(sc), "-o", str(out), "--csv", str(tmp_path), "--trajectory-rate", "5"]
    )
    assert res.exit_code == 0, res.output
    assert "stability margin" in res.output
    doc = json.loads(out.read_text())
    assert doc["objective"] == "margin"
    assert doc["status"] == "optimal"
    assert doc["predicted_max_field"] is None
    assert [r["name"] for r in doc["robots"]] == ["r1", "r2"]
    assert doc["stability_margin"] > doc["constant_speed"]["stability_margin"]
    for name in ("r1", "r2"):
        assert (tmp_path / f"{name}_speed.csv").exists()
        assert (tmp_path / f"{name}_trajectory.csv").exists()


def test_minmax_one_robot(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, ONE_ROBOT)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(
        app, ["solve", str(sc), "-o", str(out), "--objective", "minmax", "--min-margin", "0.05"]
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["predicted_max_field"] > 0
    assert doc["stability_margin"] >= 0.05 - 1e-9


def test_minmax_independent_with_two_robots_exits_2_pointing_to_synchronised(
    tmp_path: Path,
) -> None:
    sc = _scenario(tmp_path, TWO_ROBOTS)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(
        app,
        ["solve", str(sc), "-o", str(out), "--objective", "minmax", "--schedule", "independent"],
    )
    assert res.exit_code == 2
    assert "use --schedule synchronised or --objective margin" in res.output
    assert not out.exists()


def test_minmax_with_two_robots_is_synchronised_by_default(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, TWO_ROBOTS)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out), "--objective", "minmax"])
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["schedule"] == "synchronised"
    assert doc["period"] > 0
    for r in doc["robots"]:
        assert r["laps_per_period"] >= 1
        assert 0 <= r["start"] < r["breakpoints"][-1]
        # One common period: laps per period times the lap time.
        assert abs(r["laps_per_period"] * r["period"] - doc["period"]) <= 1e-6 * doc["period"]


def test_zero_minimum_speed_is_refused_for_margin_with_the_reason(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, ONE_ROBOT.replace("{min: 0.1, max: 1.0}", "{min: 0, max: 1.0}"))
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out)])
    assert res.exit_code == 2
    assert "robots[0].speed.min must be > 0 m/s for the margin objective" in res.output
    assert "grow without bound" in res.output
    assert not out.exists()


def test_zero_minimum_speed_is_fine_for_minmax(tmp_path: Path) -> None:
    # minmax optimises the peak with v_max bounding the period from below: v_min = 0 is valid.
    sc = _scenario(tmp_path, ONE_ROBOT.replace("{min: 0.1, max: 1.0}", "{min: 0, max: 1.0}"))
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out), "--objective", "minmax"])
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["status"] == "optimal"
    assert doc["predicted_max_field"] > 0


def test_minimum_speed_too_high_exits_3_naming_points_and_limit(tmp_path: Path) -> None:
    sc = _scenario(
        tmp_path,
        ONE_ROBOT.replace("min: 0.1, max: 1.0", "min: 0.95, max: 1.0").replace(
            "production: 0.1", "production: 0.6"
        ),
    )
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out)])
    assert res.exit_code == 3, res.output
    assert "cannot be stabilised" in res.output
    assert "robots[0].speed.min = 0.95 m/s" in res.output
    assert "points[" in res.output
    assert not out.exists()


def test_bad_trajectory_rate_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, ONE_ROBOT)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out), "--trajectory-rate", "0"])
    assert res.exit_code == 2
    assert "--trajectory-rate" in res.output
    assert not out.exists()


@pytest.mark.parametrize("basis", ["rectangular", "aligned", "bspline"])
def test_basis_override(tmp_path: Path, basis: str) -> None:
    sc = _scenario(tmp_path, ONE_ROBOT)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(
        app, ["solve", str(sc), "-o", str(out), "--basis", basis, "--count", "12"]
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["robots"][0]["basis"]["kind"] == basis
    assert (doc["robots"][0]["coefficients"] is not None) == (basis == "bspline")


def test_real_subprocess_stdout_has_no_solver_banner(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, ONE_ROBOT)
    out = tmp_path / "sol.json"
    proc = subprocess.run(
        [sys.executable, "-m", "persimon", "solve", str(sc), "-o", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "HiGHS" not in proc.stdout
    assert out.exists()


def test_unwritable_csv_folder_exits_2_and_writes_no_solution(tmp_path: Path) -> None:
    # The solution is written first in the pipeline; a bad --csv must still leave nothing.
    sc = _scenario(tmp_path, ONE_ROBOT)
    out = tmp_path / "sol.json"
    (tmp_path / "blocker").write_text("")
    res = CliRunner().invoke(
        app, ["solve", str(sc), "-o", str(out), "--csv", str(tmp_path / "blocker" / "csv")]
    )
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("persimon: error: cannot write the --csv folder ")
    assert res.stderr.count("\n") == 1
    assert not out.exists()


def test_unwritable_output_exits_2_without_traceback(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, ONE_ROBOT)
    (tmp_path / "blocker").write_text("")
    out = tmp_path / "blocker" / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out)])
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("persimon: error: --output ")
    assert "blocker is a file, not a folder" in res.stderr
    assert res.stderr.count("\n") == 1


@pytest.mark.parametrize("basis", ["rectangular", "bspline"])
def test_basis_override_of_an_aligned_robot_needs_count(tmp_path: Path, basis: str) -> None:
    # r2 is aligned (no count in the file): overriding to a counted basis without --count
    # used to build a 1-cell basis silently (or fail blaming robots[1].basis with count 1).
    sc = _scenario(tmp_path, TWO_ROBOTS)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out), "--basis", basis])
    assert res.exit_code == 2, res.output
    assert "robots[1] (r2)" in res.stderr
    assert "--count" in res.stderr
    assert res.stderr.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "option"),
    [(["--basis", "square"], "--basis"), (["--basis", "bspline", "--degree", "9"], "--degree")],
)
def test_bad_basis_override_names_the_option(
    tmp_path: Path, args: list[str], option: str
) -> None:
    sc = _scenario(tmp_path, ONE_ROBOT)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out), *args])
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("persimon: error:")
    assert option in res.stderr
    assert not out.exists()


def test_min_margin_with_the_margin_objective_is_refused(tmp_path: Path) -> None:
    # Was silently ignored: the file then said min_margin 0 while the user asked for 0.1.
    sc = _scenario(tmp_path, ONE_ROBOT)
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(sc), "-o", str(out), "--min-margin", "0.1"])
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("persimon: error: --min-margin 0.1 applies to --objective minmax")
    assert not out.exists()
