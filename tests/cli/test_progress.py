"""``persimon solve --progress``: stage lines on stderr only, nothing without a terminal."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from persimon.cli import app

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "minimal.yaml"


def _solve(tmp_path: Path, *extra: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(app, ["solve", str(EXAMPLE), "-o", str(tmp_path / "s.json"), *extra])
    return r.exit_code, r.stdout, r.stderr


def test_progress_lines_name_every_stage_on_stderr_and_leave_stdout_alone(tmp_path: Path) -> None:
    code, out, err = _solve(tmp_path, "--progress")
    plain_code, plain_out, plain_err = _solve(tmp_path)
    assert code == plain_code == 0
    # Not a terminal (the test runner): no stage lines by default.
    assert plain_err == ""
    stages = [line.split(":")[0] for line in err.splitlines() if line.endswith(" s")]
    assert stages == ["loading the scenario", "coverage", "solving"]
    assert out == plain_out  # stdout is the same table with or without --progress


def test_no_progress_silences_the_stages(tmp_path: Path) -> None:
    code, _, err = _solve(tmp_path, "--no-progress")
    assert (code, err) == (0, "")
