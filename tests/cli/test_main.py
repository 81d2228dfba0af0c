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
        (["simulate", str(EXAMPLE)], "Missing option '--duration'"),
        # --solution is optional only for --adaptive (the controllers come from --prior)
        (["simulate", str(EXAMPLE), "--duration", "10", "-o", "x.json"],
         "--solution is required"),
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


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["coverage", "{sc}", "-o", "{d}/out.txt"], "must end in .json (got '.txt')"),
        (["solve", "{sc}", "-o", "{d}/out.yaml"], "must end in .json (got '.yaml')"),
        (["zones", "{sc}", "-o", "{d}/out"], "must end in .json (got 'no suffix')"),
        (["simulate", "{sc}", "--solution", "{sol}", "--duration", "5", "-o", "{d}/out.txt"],
         "must end in .json or .npz"),
        (["simulate", "{sc}", "--solution", "{sol}", "--duration", "5", "-o", "{d}/ok.json",
          "--npz", "{d}/out.txt"], "--npz"),
    ],
)
def test_output_names_must_say_what_is_written(
    tmp_path: Path, args: list[str], expected: str
) -> None:
    # JSON used to be written silently into result.txt / sol.yaml / a suffix-less name.
    from typer.testing import CliRunner

    from persimon.cli import app

    sol = tmp_path / "sol.json"
    sol.write_text('{"robots": [{"name": "r1", "breakpoints": [0, 14], "speed": [1.0]},'
                   ' {"name": "r2", "breakpoints": [0, 10.0240], "speed": [0.8]}]}')
    d = tmp_path / "out"
    argv = [a.format(sc=EXAMPLE, sol=sol, d=d) for a in args]
    res = CliRunner().invoke(app, argv)
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("persimon: error: ")
    assert expected in res.stderr
    assert not d.exists()
