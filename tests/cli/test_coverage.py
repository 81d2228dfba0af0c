"""``persimon coverage``: exit codes 0 / 2 / 3, one-line errors, nothing written on error."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from persimon.cli import app

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

MINIMAL = """\
points:
  xy: [[0, 0], [2, 0], [4, 0]]
  production: 0.1
robots:
  - name: r1
    path: {waypoints: [[-1, -1], [5, -1], [5, 1], [-1, 1]]}
    footprint: {radius: 1.5}
    consumption: 2.0
    speed: {min: 0.1, max: 1.0}
    basis: {kind: rectangular, count: 40}
"""


def _run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.stdout, result.stderr


def _scenario(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_writes_arcs_in_the_documented_format(tmp_path: Path) -> None:
    out = tmp_path / "cov.json"
    code, stdout, stderr = _run("coverage", str(_scenario(tmp_path, MINIMAL)), "-o", str(out))
    assert (code, stderr) == (0, "")
    for cell in ("r1", "16.000", "3/3"):
        assert cell in stdout
    doc = json.loads(out.read_text())
    assert list(doc) == ["robots"]
    (robot,) = doc["robots"]
    assert robot["name"] == "r1"
    assert robot["path_length"] == pytest.approx(16.0)
    assert len(robot["arcs"]) == 3
    # Point (2, 0) is 1 m from the bottom edge y = -1 (s in [0, 6]) and from the top edge
    # (s in [8, 14], running from x = 5 back to x = -1). Within the 1.5 m disk on an edge at
    # distance 1 lies a chord of half-length sqrt(1.5² - 1²) = sqrt(1.25) around the foot.
    h = np.sqrt(1.25)
    np.testing.assert_allclose(robot["arcs"][1], [[3 - h, 3 + h], [8 + 3 - h, 8 + 3 + h]])


def _brute_force_cover(
    path_xy: np.ndarray, radius: float, q: np.ndarray, s: np.ndarray
) -> np.ndarray:
    """Is ``q`` within ``radius`` of the polyline point at each arc length ``s``?"""
    closed = np.vstack([path_xy, path_xy[:1]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    cum = np.r_[0.0, np.cumsum(seg)]
    x = np.interp(s, cum, closed[:, 0])
    y = np.interp(s, cum, closed[:, 1])
    return np.hypot(x - q[0], y - q[1]) <= radius


@pytest.mark.parametrize("example", ["minimal.yaml", "extensions.toml", "csv_points.yaml"])
def test_examples_arcs_agree_with_sampling(tmp_path: Path, example: str) -> None:
    from persimon.scenario import load_scenario

    out = tmp_path / "cov.json"
    code, _, stderr = _run("coverage", str(EXAMPLES / example), "-o", str(out))
    assert (code, stderr) == (0, "")
    doc = json.loads(out.read_text())
    sc = load_scenario(EXAMPLES / example)
    for robot, entry in zip(sc.robots, doc["robots"], strict=True):
        L = entry["path_length"]
        s = np.linspace(0.0, L, 4001)[:-1] + L / 8000  # avoid sampling exactly at arc ends
        for i in range(0, len(sc.points), 7):
            arcs = entry["arcs"][i]
            for a, b in arcs:
                assert 0 <= a < L
                assert a < b <= a + L
            inside = np.zeros(s.size, dtype=bool)
            for a, b in arcs:
                inside |= ((s >= a) & (s <= b)) | ((s + L >= a) & (s + L <= b))
            want = _brute_force_cover(
                np.asarray(robot.path.vertices), robot.footprint_radius, sc.points.xy[i], s
            )
            # Samples within one step of an arc end may disagree; elsewhere they must match.
            disagree = np.flatnonzero(inside != want)
            ends = np.array([e for arc in arcs for e in arc] + [0.0])
            near = (
                np.min(np.abs(((s[disagree, None] - ends[None, :]) + L / 2) % L - L / 2), axis=1)
                if disagree.size
                else np.array([])
            )
            assert np.all(near <= 2 * L / 4000)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            MINIMAL.replace("footprint:", "footprnt:"),
            "robots[0].footprnt: unknown key (did you mean 'footprint'?)",
        ),
        (
            MINIMAL.replace("min: 0.1", "min: -0.5"),
            "robots[0].speed.min: must be >= 0 m/s (got -0.5)",
        ),
        (MINIMAL.replace("min: 0.1", "min: 2.0"), "robots[0].speed.min: must be <= "),
        (MINIMAL.replace("radius: 1.5", "radius: 0"), "robots[0].footprint.radius: must be > 0 m"),
        (MINIMAL.replace("max: 1.0", "max: 0"), "robots[0].speed.max: must be > 0 m/s (got 0)"),
        (
            MINIMAL.replace("production: 0.1", "production: .nan"),
            "points.production: must be a finite number (got nan)",
        ),
        (
            MINIMAL.replace("production: 0.1", "production: -1"),
            "points.production: must be >= 0 field units/s (got -1)",
        ),
        (
            MINIMAL.replace("consumption: 2.0", "consumption: [1, 2]"),
            "robots[0].consumption: expected one value per point, 3 (got a list of 2)",
        ),
        (
            MINIMAL.replace("[5, 1], [-1, 1]", "[-1, -1]"),
            "robots[0].path.waypoints: a closed path needs at least 3 distinct waypoints (got 2)",
        ),
        (
            MINIMAL + MINIMAL[MINIMAL.index("  - name") :],
            "robots[1].name: duplicate robot name 'r1' (also robots[0].name)",
        ),
        (MINIMAL.replace("production: 0.1", "production: [0.1"), "malformed YAML at line 4"),
    ],
)
def test_bad_input_exit_2(tmp_path: Path, text: str, message: str) -> None:
    out = tmp_path / "cov.json"
    code, _, stderr = _run("coverage", str(_scenario(tmp_path, text)), "-o", str(out))
    assert code == 2
    assert stderr.startswith("persimon: error: ")
    assert message in stderr
    assert stderr.count("\n") == 1
    assert "Traceback" not in stderr
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["s.yaml"]


def test_missing_file_exit_2(tmp_path: Path) -> None:
    out = tmp_path / "cov.json"
    code, _, stderr = _run("coverage", str(tmp_path / "nope.yaml"), "-o", str(out))
    assert code == 2
    assert stderr == f"persimon: error: scenario file not found: {tmp_path / 'nope.yaml'}\n"
    assert not out.exists()


def test_uncoverable_exit_3(tmp_path: Path) -> None:
    out = tmp_path / "cov.json"
    text = MINIMAL.replace("[4, 0]]", "[4, 0], [40, 3]]")
    code, _, stderr = _run("coverage", str(_scenario(tmp_path, text)), "-o", str(out))
    assert code == 3
    assert "points[3] (40, 3) has production 0.1 but no robot ever covers it" in stderr
    assert stderr.count("\n") == 1
    assert not out.exists()


def test_consumption_not_above_production_exit_3(tmp_path: Path) -> None:
    out = tmp_path / "cov.json"
    text = MINIMAL.replace("consumption: 2.0", "consumption: [2.0, 0.1, 2.0]")
    code, _, stderr = _run("coverage", str(_scenario(tmp_path, text)), "-o", str(out))
    assert code == 3
    assert (
        "points[1] (2, 0) is covered only by robot 'r1', whose consumption 0.1 is not above "
        "its production 0.1"
    ) in stderr
    assert not out.exists()


@pytest.mark.skipif(
    shutil.which("persimon", path=str(Path(sys.executable).parent)) is None,
    reason="the persimon console script is not installed beside this python",
)
def test_real_process_has_no_traceback(tmp_path: Path) -> None:
    exe = shutil.which("persimon", path=str(Path(sys.executable).parent))
    assert exe is not None
    bad = _scenario(tmp_path, MINIMAL.replace("speed:", "sped:"))
    out = tmp_path / "cov.json"
    proc = subprocess.run(
        [exe, "coverage", str(bad), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr == (
        f"persimon: error: {bad}: robots[0].sped: unknown key (did you mean 'speed'?)\n"
    )
    assert not out.exists()


def test_unwritable_output_exit_2(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    out = blocker / "cov.json"  # a file where a folder should be
    code, _, stderr = _run("coverage", str(_scenario(tmp_path, MINIMAL)), "-o", str(out))
    assert code == 2
    assert stderr.startswith(f"persimon: error: --output {out}: ")
    assert f"{blocker} is a file, not a folder" in stderr
    assert stderr.count("\n") == 1
