"""``persimon demo --out DIR``: one real run, every file, the optimal margin wins."""

from __future__ import annotations

import json
import re
import resource
import subprocess
import sys
from pathlib import Path

import pytest

FILES = [
    "scenario.yaml",
    "solution.json",
    "simulation_optimal.json",
    "simulation_constant.json",
    "scenario.png",
    "speed.png",
    "surface.png",
    "snapshots.png",
    "max-field.png",
    "slack.png",
    "animation.gif",
    "animation.mp4",
    "report.html",
]


@pytest.fixture(scope="module")
def run(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[subprocess.CompletedProcess[str], Path, float]:
    out = tmp_path_factory.mktemp("demo") / "out"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    # The console script's module entry point, in a real process as a user would run it.
    proc = subprocess.run(
        [sys.executable, "-m", "persimon", "demo", "--out", str(out), "--quick", "--no-progress"],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
        env={"COLUMNS": "160", "PATH": "/usr/bin:/bin"},
    )
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    # CPU seconds of the demo process: unlike wall time, not inflated by other jobs sharing
    # the machine.
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return proc, out, cpu


def test_exits_0_and_writes_every_file(
    run: tuple[subprocess.CompletedProcess[str], Path, float],
) -> None:
    proc, out, _ = run
    assert proc.returncode == 0, proc.stderr
    for name in FILES:
        assert (out / name).stat().st_size > 0, name
        assert name in proc.stdout, name


def test_summary_shows_optimal_margin_above_constant_speed(
    run: tuple[subprocess.CompletedProcess[str], Path, float],
) -> None:
    proc, out, _ = run
    row = re.search(r"stability margin \(field units/s\)\s*│\s*(\S+)\s*│\s*(\S+)\s*│", proc.stdout)
    assert row is not None, proc.stdout
    optimal, constant = float(row.group(1)), float(row.group(2))
    assert optimal > 0
    assert optimal > constant
    # The printed numbers are the solution file's.
    sol = json.loads((out / "solution.json").read_text())
    assert f"{sol['stability_margin']:.4g}" == row.group(1)
    assert f"{sol['constant_speed']['stability_margin']:.4g}" == row.group(2)
    # The circle and the ellipse share a collision zone: at constant maximum speed (shorter
    # periods, more encounters) the supervisor makes robots wait.
    waits = re.search(
        r"waits at collision zones \(total\)\s*│\s*(\d+) \([^)]*\)\s*│\s*(\d+) ", proc.stdout
    )
    assert waits is not None, proc.stdout
    assert int(waits.group(2)) > 0


def test_outputs_load_back_and_agree(
    run: tuple[subprocess.CompletedProcess[str], Path, float],
) -> None:
    from persimon.controllers import load_solution
    from persimon.scenario import load_scenario
    from persimon.sim import load_simulation

    _, out, _ = run
    sc = load_scenario(out / "scenario.yaml")
    sol = load_solution(out / "solution.json", sc)
    opt = load_simulation(out / "simulation_optimal.json")
    con = load_simulation(out / "simulation_constant.json")
    assert len(sol.robots) == 3
    assert opt.duration == con.duration
    assert opt.n_points == len(sc.points.xy)
    # Constant max speed is unstable here (negative margin): its field ends higher.
    assert max(con.final_field) > max(opt.final_field)
    # The animated stretch is one period of the slowest robot, from exact snapshots.
    assert opt.snapshot_times is not None
    span = opt.snapshot_times[-1] - opt.snapshot_times[0]
    assert span == pytest.approx(max(r.period for r in sol.robots))
    from PIL import Image

    with Image.open(out / "animation.gif") as im:
        assert im.n_frames == len(opt.snapshot_times)
    html = (out / "report.html").read_text(encoding="utf-8")
    assert 'id="stability-margin"' in html
    assert 'id="animation-player"' in html


def test_figures_are_small(run: tuple[subprocess.CompletedProcess[str], Path, float]) -> None:
    _, out, _ = run
    for name in FILES:
        if name.endswith(".png"):
            assert (out / name).stat().st_size < 400_000, name


def test_runs_well_under_a_minute(
    run: tuple[subprocess.CompletedProcess[str], Path, float],
) -> None:
    # Not a benchmark: a guard against the demo growing by an order of magnitude.
    _, _, cpu_seconds = run
    assert cpu_seconds < 60


def test_out_that_is_a_file_exits_2(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from persimon.cli import app

    target = tmp_path / "taken"
    target.write_text("not a directory")
    res = CliRunner().invoke(app, ["demo", "--out", str(target), "--no-progress"])
    assert res.exit_code == 2
    assert "exists and is not a directory" in res.stderr
    assert target.read_text() == "not a directory"
