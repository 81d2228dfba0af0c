"""Issue 12: every hostile or careless input is one error line, exit 2, nothing touched.

Each case is run through the real CLI (in process, typer's runner) and checked against the
contract: the exit status, a single ``persimon: error:`` line naming the option or field,
no traceback, the inputs unchanged byte for byte and no new file.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from persimon.cli import app

from ._scenarios import ONE_ROBOT_10_CELLS as SCENARIO


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("hard")
    (d / "sc.yaml").write_text(SCENARIO)
    import yaml

    (d / "sc.json").write_text(json.dumps(yaml.safe_load(SCENARIO)))
    res = CliRunner().invoke(app, ["solve", str(d / "sc.yaml"), "-o", str(d / "sol.json")])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(app, ["simulate", str(d / "sc.yaml"), "--solution",
                                   str(d / "sol.json"), "--duration", "30", "-o",
                                   str(d / "sim.json")])
    assert res.exit_code == 0, res.output
    return d


def _snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() and not p.is_symlink()
                                    else os.readlink(p).encode() if p.is_symlink() else b"/")
            for p in sorted(d.rglob("*"))}


def refused(d: Path, *args: str, code: int = 2, names: str = "") -> str:
    """Run ``persimon args`` and check the error contract; return the message."""
    before = _snapshot(d)
    res = CliRunner().invoke(app, list(args))
    assert res.exit_code == code, (res.exit_code, res.output, res.exception)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    err = res.stderr
    assert err.startswith("persimon: error: "), err
    assert err.count("\n") == 1, err
    assert "Traceback" not in err
    assert ".rs:" not in err
    assert "site-packages" not in err
    if names:
        assert names in err, err
    assert _snapshot(d) == before, "the command touched its folder"
    return err


# ---------------------------------------------------------------- input destroyed


@pytest.mark.parametrize(
    "make",
    [
        lambda d: ["solve", str(d / "sc.json"), "-o", str(d / "sc.json")],
        lambda d: ["solve", str(d / "sc.json"), "-o", str(d / "x" / ".." / "sc.json")],
        lambda d: ["coverage", str(d / "sc.json"), "-o", str(d / "sc.json")],
        lambda d: ["coverage", str(d / "sc.json"), "-o", str(d / "link.json")],
        lambda d: ["coverage", str(d / "link.json"), "-o", str(d / "sc.json")],
        lambda d: ["coverage", str(d / "sc.json"), "-o", str(d / "hard.json")],
        lambda d: ["simulate", str(d / "sc.yaml"), "--solution", str(d / "sol.json"),
                   "--duration", "5", "-o", str(d / "sol.json")],
        lambda d: ["simulate", str(d / "sc.yaml"), "--solution", str(d / "sol.json"),
                   "--duration", "5", "-o", str(d / "sim2.json"), "--initial-field",
                   str(d / "sim2.json")],
        lambda d: ["zones", str(d / "sc.json"), "-o", str(d / "sc.json")],
        lambda d: ["zones", str(d / "sc.yaml"), "--solution", str(d / "sol.json"), "-o",
                   str(d / "sol.json")],
        lambda d: ["replay", str(d / "sim.json"), "-o", str(d / "sim.json")],
        lambda d: ["plan-paths", str(d / "sc.yaml"), "--robots", "1", "-o", str(d / "sc.yaml")],
    ],
)
def test_an_output_that_is_an_input_is_refused(files: Path, make: object,
                                                tmp_path: Path) -> None:
    d = tmp_path
    for name in ("sc.yaml", "sc.json", "sol.json", "sim.json"):
        (d / name).write_bytes((files / name).read_bytes())
    (d / "x").mkdir()
    (d / "link.json").symlink_to(d / "sc.json")
    os.link(d / "sc.json", d / "hard.json")
    (d / "sim2.json").write_text("[0, 0, 0, 0, 0, 0, 0]")
    args = make(d)  # type: ignore[operator]
    err = refused(d, *args)
    assert "same file as the input" in err


def test_an_existing_symlink_output_is_written_through(files: Path, tmp_path: Path) -> None:
    # Decision (docs/limits.md): a link is written through, like the shell's ">".
    real = tmp_path / "real.json"
    real.write_text("old")
    (tmp_path / "link.json").symlink_to(real)
    res = CliRunner().invoke(app, ["coverage", str(files / "sc.yaml"), "-o",
                                   str(tmp_path / "link.json")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "link.json").is_symlink()
    assert "robots" in json.loads(real.read_text())


def test_two_outputs_that_are_one_file_are_refused(files: Path, tmp_path: Path) -> None:
    out = tmp_path / "a.gif"
    refused(tmp_path, "animate", str(files / "sc.yaml"), "--simulation", str(files / "sim.json"),
            "-o", str(out), "-o", str(out), names="same file as --output")


# ---------------------------------------------------------------- outputs: folders, errno


def test_a_missing_output_folder_is_exit_2_not_created(files: Path, tmp_path: Path) -> None:
    err = refused(tmp_path, "solve", str(files / "sc.yaml"), "-o", str(tmp_path / "no" / "s.json"))
    assert "does not exist; create it first" in err


def test_a_file_in_place_of_a_folder_is_named_not_file_exists(files: Path,
                                                               tmp_path: Path) -> None:
    (tmp_path / "afile").write_text("x")
    err = refused(tmp_path, "solve", str(files / "sc.yaml"), "-o",
                  str(tmp_path / "afile" / "o.json"))
    assert "afile is a file, not a folder" in err
    assert "File exists" not in err


def test_an_output_that_is_a_folder_is_refused(files: Path, tmp_path: Path) -> None:
    (tmp_path / "d.json").mkdir()
    refused(tmp_path, "coverage", str(files / "sc.yaml"), "-o", str(tmp_path / "d.json"),
            names="is a folder")


def test_run_log_needs_the_jsonl_suffix(files: Path, tmp_path: Path) -> None:
    refused(tmp_path, "run", str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
            "--duration", "1", "--log", str(tmp_path / "o.txt"), names="--log")


# ---------------------------------------------------------------- runaway memory and time


@pytest.mark.parametrize("target", ["/dev/zero", "folder", "missing"])
def test_special_and_missing_inputs_are_refused(files: Path, tmp_path: Path,
                                                target: str) -> None:
    (tmp_path / "folder").mkdir()
    link = tmp_path / "sc.yaml"
    link.symlink_to(target if target.startswith("/") else tmp_path / target)
    refused(tmp_path, "coverage", str(link), "-o", str(tmp_path / "c.json"),
            names="scenario file")
    refused(tmp_path, "simulate", str(files / "sc.yaml"), "--solution", str(link),
            "--duration", "5", "-o", str(tmp_path / "s.json"), names="--solution")


def test_dev_zero_scenario_fails_within_a_second_from_the_library(tmp_path: Path) -> None:
    from persimon.errors import ScenarioError
    from persimon.scenario import load_scenario

    link = tmp_path / "z.yaml"
    link.symlink_to("/dev/zero")
    t = time.perf_counter()
    with pytest.raises(ScenarioError, match="not a regular file"):
        load_scenario(link)
    assert time.perf_counter() - t < 1.0


def test_the_input_size_limit_is_stated_and_can_be_raised(
    files: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    size = (files / "sc.yaml").stat().st_size
    monkeypatch.setenv("PERSIMON_MAX_INPUT_BYTES", str(size - 1))
    refused(tmp_path, "coverage", str(files / "sc.yaml"), "-o", str(tmp_path / "c.json"),
            names="PERSIMON_MAX_INPUT_BYTES")
    monkeypatch.setenv("PERSIMON_MAX_INPUT_BYTES", str(size))
    res = CliRunner().invoke(app, ["coverage", str(files / "sc.yaml"), "-o",
                                   str(tmp_path / "c.json")])
    assert res.exit_code == 0, res.output


def test_a_yaml_alias_bomb_is_refused(tmp_path: Path) -> None:
    # 9 levels of 9 aliases: 9^9 ≈ 3.9e8 nodes from 90 written ones.
    lines = ['l0: &l0 ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    lines += [f"l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * 9)}]" for k in range(1, 9)]
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join(lines) + "\n")
    t = time.perf_counter()
    err = refused(tmp_path, "coverage", str(bomb), "-o", str(tmp_path / "c.json"))
    assert time.perf_counter() - t < 5.0
    assert "alias" in err
    assert "bomb.yaml" in err


def test_a_recursive_alias_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "rec.yaml"
    f.write_text("points: &p {xy: *p}\n")
    refused(tmp_path, "coverage", str(f), "-o", str(tmp_path / "c.json"), names="recursive")


def test_aliases_that_expand_a_little_are_still_fine(tmp_path: Path) -> None:
    f = tmp_path / "a.yaml"
    f.write_text(SCENARIO.replace("speed: {min: 0.1, max: 1.0}", "speed: &s {min: 0.1, max: 1.0}")
                 + "  - name: r2\n    path: {circle: {center: [2, 0], radius: 1.5}}\n"
                   "    footprint: {radius: 0.8}\n    consumption: 2.0\n    speed: *s\n"
                   "    basis: {kind: aligned}\n")
    res = CliRunner().invoke(app, ["coverage", str(f), "-o", str(tmp_path / "c.json")])
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["solve", "{sc}", "-o", "{out}/s.json", "--count", "100000000"], "--count 100000000"),
        (["solve", "{sc}", "-o", "{out}/s.json", "--count", "0"], "--count"),
        (["solve", "{sc}", "-o", "{out}/s.json", "--trajectory-rate", "1e9"],
         "--trajectory-rate"),
        (["solve", "{sc}", "-o", "{out}/s.json", "--trajectory-rate", "nan"],
         "--trajectory-rate"),
        (["simulate", "{sc}", "--solution", "{sol}", "--duration", "5", "-o", "{out}/s.json",
          "--samples", "1000000000"], "--samples 1000000000"),
        (["simulate", "{sc}", "--solution", "{sol}", "--duration", "5", "-o", "{out}/s.json",
          "--snapshots", "100000000"], "--snapshots 100000000"),
        (["simulate", "{sc}", "--solution", "{sol}", "--duration", "1e300", "-o",
          "{out}/s.json"], "--duration"),
        (["simulate", "{sc}", "--solution", "{sol}", "--duration", "5", "-o", "{out}/s.json",
          "--random-production", "1e12"], "--random-production"),
        (["animate", "{sc}", "--simulation", "{sim}", "-o", "{out}/a.gif", "--frames",
          "100000"], "--frames 100000"),
        (["report", "{sc}", "--solution", "{sol}", "-o", "{out}/r.html", "--frames",
          "100000"], "--frames 100000"),
    ],
)
def test_counts_and_rates_are_checked_before_allocating(files: Path, tmp_path: Path,
                                                        args: list[str], names: str) -> None:
    sub = {"sc": str(files / "sc.yaml"), "sol": str(files / "sol.json"),
           "sim": str(files / "sim.json"), "out": str(tmp_path)}
    t = time.perf_counter()
    err = refused(tmp_path, *[a.format(**sub) for a in args], names=names)
    assert time.perf_counter() - t < 5.0  # in process: no start-up; the LP of 10 cells is fast
    if "1e9" in args or "100000000" in args or "1000000000" in args or "100000" in args:
        assert "would allocate about" in err
        assert "PERSIMON_MAX_MEMORY_BYTES" in err


def test_trajectory_rate_is_refused_before_the_solution_is_written(files: Path,
                                                                   tmp_path: Path) -> None:
    refused(tmp_path, "solve", str(files / "sc.yaml"), "-o", str(tmp_path / "s.json"),
            "--trajectory-rate", "1e9")
    assert not (tmp_path / "s.json").exists()


# ---------------------------------------------------------------- tracebacks


@pytest.mark.parametrize("dpi", ["0", "-5", "100000", "nan", "inf"])
def test_plot_dpi_out_of_range(files: Path, tmp_path: Path, dpi: str) -> None:
    refused(tmp_path, "plot", str(files / "sc.yaml"), "-o", str(tmp_path / "f.png"), "--dpi",
            dpi, names="--dpi")


def test_demo_into_an_unwritable_place(tmp_path: Path) -> None:
    err = refused(tmp_path, "demo", "--out", "/proc/demo", "--no-progress")
    assert "/proc/demo" in err


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["clear-zone", "--zone", "0", "--robot", "", "--connect", "tcp/127.0.0.1:9"],
         "--robot"),
        (["clear-zone", "--zone", "0", "--robot", "r1", "--connect", "bogus"], "--connect"),
        (["agent", "{sc}", "--solution", "{sol}", "--robot", "r1", "--listen", "bogus"],
         "--listen"),
        (["agent", "{sc}", "--solution", "{sol}", "--robot", "r1", "--connect",
          "tcp/127.0.0.1:99999"], "--connect"),
        (["agent", "{sc}", "--solution", "{sol}", "--robot", "r1", "--zenoh-config",
          "{garbage}", "--duration", "1"], "--zenoh-config"),
        (["agent", "{sc}", "--solution", "{sol}", "--robot", "r1", "--base-port", "70000"],
         "--base-port"),
        (["run", "{sc}", "--solution", "{sol}", "--duration", "1", "--log", "{out}/l.jsonl",
          "--base-port", "70000"], "--base-port"),
        (["agent", "{sc}", "--solution", "{sol}", "--robot", "r1", "--session", "a/b"],
         "--session"),
        (["clear-zone", "--zone", "0", "--robot", "r1", "--connect", "tcp/127.0.0.1:9",
          "--session", "x*"], "--session"),
        (["agent", "{sc}", "--solution", "{sol}", "--robot", "r1", "--epoch", "nan"],
         "--epoch"),
        (["agent", "{sc}", "--solution", "{sol}", "--robot", "r1", "--speedup", "inf"],
         "--speedup"),
        (["agent", "{sc}", "--solution", "{sol}", "--robot", "r1", "--start", "-3"],
         "--start"),
        (["agent", "{sc}", "--solution", "{sol}", "--robot", "r1", "--start", "999"],
         "--start"),
        (["run", "{sc}", "--solution", "{sol}", "--duration", "inf", "--log", "{out}/l.jsonl"],
         "--duration"),
        (["run", "{sc}", "--solution", "{sol}", "--duration", "nan", "--log", "{out}/l.jsonl"],
         "--duration"),
        (["simulate", "{sc}", "--solution", "{sol}", "--duration", "inf", "-o", "{out}/s.json"],
         "--duration"),
        (["plot", "{sc}", "-k", "snapshot", "--simulation", "{sim}", "--time", "nan", "-o",
          "{out}/f.png"], "--time"),
    ],
)
def test_runtime_and_time_options(files: Path, tmp_path: Path, args: list[str],
                                  names: str) -> None:
    garbage = files / "garbage.json"
    garbage.write_text("{garbage")
    sub = {"sc": str(files / "sc.yaml"), "sol": str(files / "sol.json"),
           "sim": str(files / "sim.json"), "out": str(tmp_path), "garbage": str(garbage)}
    t = time.perf_counter()
    refused(tmp_path, *[a.format(**sub) for a in args], names=names)
    assert time.perf_counter() - t < 10.0


@pytest.mark.network
@pytest.mark.timeout(60)
def test_clear_zone_with_nobody_listening_is_a_runtime_failure(tmp_path: Path) -> None:
    # Port 9 (discard) on loopback: nothing of a persimon session answers there.
    err = refused(tmp_path, "clear-zone", "--zone", "0", "--robot", "r1", "--connect",
                  "tcp/127.0.0.1:9", code=6)
    assert "no agent acknowledged" in err


# ---------------------------------------------------------------- messages with their field


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (("[4, 0]", "[1e300, 0]"), "points"),
        (("footprint: {radius: 0.8}", "footprint: {radius: 1e12}"), "robots[0].footprint"),
        (("min: 0.1", "min: 0"), "robots[0].speed.min"),
    ],
)
def test_scenario_messages_name_the_file_and_field(tmp_path: Path, edit: tuple[str, str],
                                                   field: str) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(SCENARIO.replace(*edit))
    err = refused(tmp_path, "solve", str(f), "-o", str(tmp_path / "s.json"))
    assert f"{f}: " in err, err
    assert field in err, err


def test_collinear_spline_control_points_are_refused(tmp_path: Path) -> None:
    # Out and back along y = 0: the periodic spline overshoots the end points (0.016 m for
    # these points) while every curvature sample is 0, so no bound could be stated.
    f = tmp_path / "line.yaml"
    f.write_text(SCENARIO.replace(
        "path: {waypoints: [[-1, -0.5], [5, -0.5], [5, 0.5], [-1, 0.5]]}",
        "path: {spline: {control_points: [[0, 0], [1, 0], [3, 0], [4, 0]]}}"))
    refused(tmp_path, "coverage", str(f), "-o", str(tmp_path / "c.json"),
            names="robots[0].path")


# ---------------------------------------------------------------- false success


def test_simulating_speeds_outside_the_limits_is_refused_or_warned(files: Path,
                                                                   tmp_path: Path) -> None:
    doc = json.loads((files / "sol.json").read_text())
    doc["robots"][0]["speed"] = [5.0 for _ in doc["robots"][0]["speed"]]  # max is 1 m/s
    fast = tmp_path / "fast.json"
    fast.write_text(json.dumps(doc))
    args = ["simulate", str(files / "sc.yaml"), "--solution", str(fast), "--duration", "5",
            "-o", str(tmp_path / "s.json")]
    err = refused(tmp_path, *args, names="--ignore-limits")
    assert "r1" in err
    res = CliRunner().invoke(app, [*args, "--ignore-limits"])
    assert res.exit_code == 0, res.output
    assert "warning" in res.stderr
    assert "outside" in res.stderr


# ---------------------------------------------------------------- start-up


def test_simulate_does_not_import_the_lp_solver(files: Path, tmp_path: Path) -> None:
    code = (
        "import sys; from persimon.cli import main; sys.argv = ['persimon', 'simulate', "
        f"{str(files / 'sc.yaml')!r}, '--solution', {str(files / 'sol.json')!r}, "
        f"'--duration', '5', '-o', {str(tmp_path / 's.json')!r}]\n"
        "try:\n    main()\nexcept SystemExit as e:\n    assert e.code in (0, None), e.code\n"
        "print('highspy' in sys.modules)"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split()[-1] == "False", p.stdout


def test_solve_of_a_missing_file_imports_no_heavy_module(tmp_path: Path) -> None:
    code = (
        "import sys; from persimon.cli import main; sys.argv = ['persimon', 'solve', "
        f"{str(tmp_path / 'missing.yaml')!r}, '-o', {str(tmp_path / 's.json')!r}]\n"
        "try:\n    main()\nexcept SystemExit as e:\n    assert e.code == 2, e.code\n"
        "print(*(m in sys.modules for m in ('highspy', 'matplotlib', 'zenoh', "
        "'persimon.controllers')))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["False"] * 4, p.stdout
    assert "scenario file not found" in p.stderr
