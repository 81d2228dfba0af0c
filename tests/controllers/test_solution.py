"""Solution files: round trip, validation with field paths, CSV exports."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from persimon.controllers import (
    ControlProblem,
    RobotProblem,
    Status,
    load_solution,
    solve,
    write_solution,
    write_speed_csv,
    write_trajectory_csv,
)
from persimon.errors import SolutionFileError
from persimon.geometry import ClosedPath, disk_coverage


def _problem() -> ControlProblem:
    path = ClosedPath.polyline([[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])
    xy = np.array([[1.0, 0.2], [3.5, 1.0], [2.0, 1.9], [0.1, 1.0]])
    cov = disk_coverage(path, 0.6, xy)
    r = RobotProblem(
        "r1",
        cov,
        np.full(4, 2.0),
        np.array([0.0, path.length]),
        np.array([0.2]),
        np.array([1.0]),
        count=12,
        path=path,
    )
    return ControlProblem(np.full(4, 0.1), (r,), xy)


def test_round_trip_keeps_speeds_and_recomputes_the_margin(tmp_path: Path) -> None:
    pb = _problem()
    sol = solve(pb)
    f = write_solution(sol, tmp_path / "s.json")
    doc = json.loads(f.read_text())
    for key in (
        "objective",
        "status",
        "stability_margin",
        "predicted_max_field",
        "robots",
        "slack",
        "binding_points",
        "constant_speed",
    ):
        assert key in doc
    r0 = doc["robots"][0]
    assert r0["breakpoints"][0] == 0
    assert r0["breakpoints"][-1] == pytest.approx(12.0)
    assert len(r0["speed"]) == len(r0["breakpoints"]) - 1
    back = load_solution(f, pb)
    assert back.status is Status.OPTIMAL
    np.testing.assert_allclose(back.robots[0].profile.speed, sol.robots[0].profile.speed)
    assert back.stability_margin == pytest.approx(sol.stability_margin, rel=1e-12)


def test_minimal_file_loads(tmp_path: Path) -> None:
    f = tmp_path / "m.json"
    f.write_text(
        json.dumps({"robots": [{"name": "r1", "breakpoints": [0, 6, 12], "speed": [0.5, 1.0]}]})
    )
    sol = load_solution(f, _problem())
    assert sol.robots[0].period == pytest.approx(18.0)
    assert np.isfinite(sol.stability_margin)


@pytest.mark.parametrize(
    ("robots", "match"),
    [
        ([{"name": "zz", "breakpoints": [0, 12], "speed": [1.0]}], r"robots\[\*\]\.name"),
        (
            [{"name": "r1", "breakpoints": [0, 11], "speed": [1.0]}],
            r"robots\[0\]\.breakpoints\[-1\] must be the path length 12",
        ),
        (
            [{"name": "r1", "breakpoints": [0, 6, 12], "speed": [1.0, 0.0]}],
            r"robots\[0\]\.speed\[1\] must be a speed > 0",
        ),
        ([{"name": "r1", "breakpoints": [0, 12], "speed": "fast"}], r"robots\[0\]\.speed must be"),
        # The bad element is named, not the whole (possibly huge) list.
        (
            [{"name": "r1", "breakpoints": [0, 6, 12], "speed": [1.0, "fast"]}],
            r"robots\[0\]\.speed\[1\] must be a number \(got 'fast'\)$",
        ),
        (
            [{"name": "r1", "breakpoints": [0, True, 12], "speed": [1.0, 1.0]}],
            r"robots\[0\]\.breakpoints\[1\] must be a number \(got True\)$",
        ),
        ([], "robots must be a non-empty list"),
    ],
)
def test_invalid_files_name_the_field(tmp_path: Path, robots: list, match: str) -> None:
    f = tmp_path / "bad.json"
    f.write_text(json.dumps({"robots": robots}))
    with pytest.raises(SolutionFileError, match=match):
        load_solution(f, _problem())


def test_speed_and_trajectory_csv(tmp_path: Path) -> None:
    pb = _problem()
    sol = solve(pb)
    (speed_csv,) = write_speed_csv(sol, tmp_path)
    rows = np.loadtxt(speed_csv, delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, 2], sol.robots[0].profile.speed)
    r = pb.robots[0]
    (traj,) = write_trajectory_csv(sol, [r.path], [0.0], 10.0, tmp_path)
    data = np.loadtxt(traj, delimiter=",", skiprows=1)
    assert traj.read_text().splitlines()[0] == "t,x,y,heading,speed"
    np.testing.assert_allclose(np.diff(data[:, 0]), 0.1, atol=1e-9)
    assert data[-1, 0] < sol.robots[0].period <= data[-1, 0] + 0.1 + 1e-9
    # Consecutive samples move by at most speed · dt along the path (straight chords).
    step = np.hypot(np.diff(data[:, 1]), np.diff(data[:, 2]))
    assert np.all(step <= 1.0 * 0.1 + 1e-9)
    # Heading of the first edge (along +x) is 0.
    assert data[0, 3] == pytest.approx(0.0)


def test_plot_returns_artists_without_showing() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sol = solve(_problem())
    fig, ax = plt.subplots()
    artists = sol.plot(ax)
    assert len(artists) == 1
    assert ax.get_xlabel() == "arc length s (m)"
    plt.close(fig)


@pytest.mark.parametrize("which", ["report", "demo", "demo_limited"])
def test_loading_with_the_scenario_gives_back_the_written_margin_exactly(
    which: str, tmp_path: Path
) -> None:
    # load_solution(f, scenario) recomputes the margin and slack as `solve` verified them
    # (cell speeds without acceleration limits, the drivable motion with them), so a report
    # or a comparison shows the file's number to the last digit. With the drivable motion for
    # unlimited robots too, the report scenario's margin came back 3e-16 lower.
    import yaml

    from persimon.demo import demo_scenario_text
    from persimon.scenario import scenario_from_dict

    if which == "report":
        from report.conftest import SCENARIO  # as tests/cli/test_visual.py imports it

        doc = SCENARIO
    else:
        doc = yaml.safe_load(demo_scenario_text())
        if which == "demo":
            for r in doc["robots"]:
                r["speed"].pop("max_accel", None)
                r["speed"].pop("max_decel", None)
    sc = scenario_from_dict(doc)
    f = write_solution(solve(sc), tmp_path / "s.json")
    written = json.loads(f.read_text())
    back = load_solution(f, sc)
    assert back.stability_margin == written["stability_margin"]
    assert back.slack.tolist() == written["slack"]
