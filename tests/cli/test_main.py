"""The console script's error boundary for usage errors (``persimon.cli.main``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "minimal.yaml"


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["simulate", str(EXAMPLE)], "Missing option '--solution'"),
        (["solve", str(EXAMPLE), "-o", "x.json", "--count", "abc"], "'--count'"),
        (["solve", str(EXAMPLE), "-o", "x.json", "--bogus"], "No such option: --bogus"),
    ],
)
def test_usage_errors_are_one_line_exit_2(tmp_path: Path, args: list[str], expected: str) -> None:
    # typer used to print a multi-line box (Usage:, Try ..., a framed Error) for these.
    p = subprocess.run([sys.executable, "-m", "persimon", *args], capture_output=True,
                       text=True, timeout=60, cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.startswith("persimon: error: ")
    assert expected in p.stderr
    assert p.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_help_and_success_keep_exit_0(tmp_path: Path) -> None:
    p = subprocess.run([sys.executable, "-m", "persimon", "solve", "--help"],
                       capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert p.returncode == 0
    assert "--objective" in p.stdout
