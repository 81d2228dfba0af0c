"""``persimon plot``, ``animate`` and ``report`` through typer's CliRunner."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from persimon.cli import app

# Two robots on circles over a 4 m x 2 m grid of 45 points, a hot spot near the top of the
# left circle: the scenario the report tests build, defined once in tests/report/conftest.py.
from report.conftest import SCENARIO


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """scenario.yaml, solution.json, optimal.json (with snapshots), constant.json (without)."""
    from persimon.controllers import solve, write_solution
    from persimon.motion import SpeedProfile
    from persimon.scenario import load_scenario
    from persimon.sim import simulate, write_simulation

    d = tmp_path_factory.mktemp("visual")
    (d / "scenario.yaml").write_text(yaml.safe_dump(SCENARIO), encoding="utf-8")
    sc = load_scenario(d / "scenario.yaml")
    sol = solve(sc)
    write_solution(sol, d / "solution.json")
    duration = 60.0
    write_simulation(
        d / "optimal.json",
        simulate(sc, sol, duration, samples=120, snapshot_times=np.linspace(0, duration, 7)),
    )
    const = [SpeedProfile(r.speed.breakpoints, r.speed.v_max) for r in sc.robots]
    write_simulation(d / "constant.json", simulate(sc, const, duration, samples=120))
    # Random production: its field cannot be recomputed from the trajectories alone.
    write_simulation(d / "random.json", simulate(sc, const, duration, samples=120,
                                                 random_production=2.0, seed=1))
    # A simulation of a different scenario (one robot), to be refused.
    one = {**SCENARIO, "robots": SCENARIO["robots"][:1]}
    (d / "one.yaml").write_text(yaml.safe_dump(one), encoding="utf-8")
    sc1 = load_scenario(d / "one.yaml")
    write_simulation(d / "other.json", simulate(sc1, solve(sc1), 10.0, samples=10))
    return d


def _run(*args: Any) -> Any:
    return CliRunner().invoke(app, [str(a) for a in args])


def _png_size(path: Path) -> tuple[int, int]:
    from PIL import Image

    with Image.open(path) as im:
        assert im.format == "PNG"
        return im.size


@pytest.mark.parametrize(
    ("kind", "extra"),
    [
        ("map", ["--zones"]),
        ("speed", ["--solution", "solution.json", "--robot", "right"]),
        ("speed", ["--solution", "solution.json"]),
        ("surface", ["--simulation", "optimal.json"]),
        ("snapshot", ["--simulation", "optimal.json", "--time", "20"]),
        ("max-field", ["--simulation", "optimal.json", "--simulation", "constant.json"]),
        ("slack", ["--solution", "solution.json"]),
    ],
)
def test_plot_writes_each_kind(files: Path, kind: str, extra: list[str], tmp_path: Path) -> None:
    out = tmp_path / f"{kind}.png"
    args = [a if not a.endswith(".json") else files / a for a in extra]
    res = _run("plot", files / "scenario.yaml", "--kind", kind, "-o", out, "--dpi", 50, *args)
    assert res.exit_code == 0, res.output
    w, h = _png_size(out)
    assert w > 100
    assert h > 100
    assert f"wrote {out}" in res.output


def test_plot_speed_of_all_robots_stacks_one_row_per_robot(files: Path, tmp_path: Path) -> None:
    one, both = tmp_path / "one.png", tmp_path / "both.png"
    for out, extra in ((one, ["--robot", "left"]), (both, [])):
        res = _run(
            "plot",
            files / "scenario.yaml",
            "--kind",
            "speed",
            "--solution",
            files / "solution.json",
            "-o",
            out,
            "--dpi",
            40,
            *extra,
        )
        assert res.exit_code == 0, res.output
    # 4 in per robot row: two rows are twice as tall.
    assert _png_size(both)[1] == 2 * _png_size(one)[1]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--kind", "pie"], "--kind must be one of map, speed"),
        (["--kind", "speed"], "--kind speed needs --solution FILE"),
        (["--kind", "surface"], "--kind surface needs --simulation FILE"),
        (["--kind", "map", "-o", "x.jpg"], "the file name must end in .png or .svg or .pdf"),
        (
            ["--kind", "snapshot", "--simulation", "constant.json", "--time", "61"],
            "--time 61 is outside the simulated run [0, 60] s",
        ),
        (
            ["--kind", "snapshot", "--simulation", "random.json", "--time", "3"],
            "does not reproduce it",
        ),
        (
            ["--kind", "surface", "--simulation", "other.json"],
            "the simulation has robots ['left'] and 45 points but the scenario has robots "
            "['left', 'right']",
        ),
        (["--kind", "speed", "--solution", "missing.json"], "missing.json"),
        (
            ["--kind", "speed", "--solution", "solution.json", "--robot", "mid"],
            "--robot 'mid' is not in the scenario",
        ),
    ],
)
def test_plot_bad_input_exits_2_and_writes_nothing(
    files: Path, tmp_path: Path, args: list[str], message: str
) -> None:
    args = [str(files / a) if a.endswith(".json") else a for a in args]
    out = tmp_path / "fig.png"
    if "-o" not in args:
        args += ["-o", str(out)]
    res = _run("plot", files / "scenario.yaml", *args)
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("persimon: error: ")
    assert message in res.stderr
    assert list(tmp_path.iterdir()) == []


def test_plot_missing_scenario_exits_2(tmp_path: Path) -> None:
    res = _run("plot", tmp_path / "none.yaml", "--kind", "map", "-o", tmp_path / "m.png")
    assert res.exit_code == 2
    assert not (tmp_path / "m.png").exists()


def test_animate_writes_gif_and_mp4(files: Path, tmp_path: Path) -> None:
    from PIL import Image

    gif, mp4 = tmp_path / "a.gif", tmp_path / "a.mp4"
    res = _run(
        "animate",
        files / "scenario.yaml",
        "--solution",
        files / "solution.json",
        "--simulation",
        files / "optimal.json",
        "-o",
        gif,
        "-o",
        mp4,
        "--frames",
        4,
        "--dpi",
        30,
        "--no-progress",
    )
    assert res.exit_code == 0, res.output
    with Image.open(gif) as im:
        assert im.n_frames == 4
    assert mp4.stat().st_size > 1000


def test_animate_reruns_a_simulation_without_snapshots(files: Path, tmp_path: Path) -> None:
    from PIL import Image

    gif = tmp_path / "c.gif"
    res = _run(
        "animate",
        files / "scenario.yaml",
        "--simulation",
        files / "constant.json",
        "-o",
        gif,
        "--frames",
        3,
        "--dpi",
        30,
        "--no-progress",
    )
    assert res.exit_code == 0, res.output
    with Image.open(gif) as im:
        assert im.n_frames == 3


def test_animate_bad_suffix_exits_2_and_writes_nothing(files: Path, tmp_path: Path) -> None:
    res = _run(
        "animate",
        files / "scenario.yaml",
        "--simulation",
        files / "optimal.json",
        "-o",
        tmp_path / "a.gif",
        "-o",
        tmp_path / "a.avi",
        "--no-progress",
    )
    assert res.exit_code == 2
    assert "must end in .gif or .mp4" in res.stderr
    assert list(tmp_path.iterdir()) == []


def test_report_writes_one_self_contained_file(files: Path, tmp_path: Path) -> None:
    import json

    out = tmp_path / "r.html"
    res = _run(
        "report",
        files / "scenario.yaml",
        "--solution",
        files / "solution.json",
        "--simulation",
        files / "optimal.json",
        "--simulation",
        files / "constant.json",
        "-o",
        out,
        "--frames",
        5,
        "--no-progress",
        "--title",
        "test report",
    )
    assert res.exit_code == 0, res.output
    text = out.read_text(encoding="utf-8")
    assert "<title>test report</title>" in text
    for key in ("scenario", "speed", "surface", "snapshots", "max-field", "slack"):
        assert f'<figure id="figure-{key}"' in text
    data = json.loads(re.search(r'id="persimon-data">(.*?)</script>', text, re.S).group(1))
    sol = json.loads((files / "solution.json").read_text())
    assert data["margin"]["optimal"] == sol["stability_margin"]
    assert len(data["animation"]["frames"]) == 5
    assert "<td>optimal</td>" in text  # simulation table rows, named after the files
    assert "<td>constant</td>" in text


def test_report_mismatched_simulation_exits_2(files: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.html"
    res = _run(
        "report",
        files / "scenario.yaml",
        "--solution",
        files / "solution.json",
        "--simulation",
        files / "other.json",
        "-o",
        out,
        "--no-progress",
    )
    assert res.exit_code == 2
    assert "pass the simulation of the same scenario" in res.stderr
    assert not out.exists()


def test_animate_with_the_progress_bar(files: Path, tmp_path: Path) -> None:
    # The default: a rich progress bar on stderr, which must not break a non-terminal run.
    gif = tmp_path / "p.gif"
    res = _run(
        "animate",
        files / "scenario.yaml",
        "--simulation",
        files / "optimal.json",
        "-o",
        gif,
        "--frames",
        2,
        "--dpi",
        30,
    )
    assert res.exit_code == 0, res.output
    assert gif.stat().st_size > 0


def test_field_at_a_time_without_snapshot_is_the_exact_field_then(files: Path) -> None:
    # `plot --kind snapshot --time T` used to refuse every T but the end for files written by
    # `persimon simulate` (which keeps no snapshots). Oracle: a separate, shorter simulation
    # that ENDS at T (its final field, no snapshot code involved).
    from persimon.cli._visual import _instant
    from persimon.motion import SpeedProfile
    from persimon.scenario import load_scenario
    from persimon.sim import load_simulation, simulate

    sc = load_scenario(files / "scenario.yaml")
    const = [SpeedProfile(r.speed.breakpoints, r.speed.v_max) for r in sc.robots]
    t, field = _instant(sc, load_simulation(files / "constant.json"), 23.5)
    assert t == 23.5
    want = simulate(sc, const, 23.5, samples=10).final_field
    np.testing.assert_allclose(field, want, rtol=1e-9, atol=1e-12)
    assert field.max() > 0
    res = _run("plot", files / "scenario.yaml", "--kind", "snapshot", "--simulation",
               files / "constant.json", "--time", "23.5", "-o", files / "snap_23.png")
    assert res.exit_code == 0, res.output
    assert (files / "snap_23.png").stat().st_size > 0
