"""CLI text that tells the truth: laps that count waiting, help that reflows evenly."""

from __future__ import annotations

from types import SimpleNamespace as Ns

import numpy as np
from typer.testing import CliRunner

from persimon.cli import app


def test_laps_count_the_waiting() -> None:
    from persimon.cli._simulate import _laps_driven

    # 1500 s run on a 10 m loop at 1 m/s: robot a waits 840 s, so it drives 66 m = 6.6 laps
    # (not 150), waiting 840/1500 = 56.0% of the time; robot b never waits: 150 laps.
    a = Ns(t=np.array([0.0, 30.0, 870.0, 1500.0]), s=np.array([0.0, 30.0, 30.0, 660.0]),
           length=100.0)
    b = Ns(t=np.array([0.0, 1500.0]), s=np.array([0.0, 1500.0]), length=10.0)
    text = _laps_driven(Ns(robot_names=("a", "b"), trajectories=(a, b)))
    assert text == "a 6.6 laps, 56.0% waiting; b 150.0 laps, 0.0% waiting"
    assert _laps_driven(Ns(robot_names=("b",), trajectories=(b,))) == "150.0 laps"


def test_help_paragraphs_reflow_to_the_terminal() -> None:
    for command in ("zones", "report", "demo", "simulate"):
        res = CliRunner().invoke(app, [command, "--help"], env={"COLUMNS": "80"}, terminal_width=80)
        assert res.exit_code == 0
        lines = res.output.splitlines()
        head = lines[: next(i for i, ln in enumerate(lines) if ln.startswith("╭"))]
        paragraphs: list[list[str]] = [[]]
        for ln in head[3:]:
            if ln.strip():
                paragraphs[-1].append(ln.rstrip())
            elif paragraphs[-1]:
                paragraphs.append([])
        for par in paragraphs:
            # Every line but a paragraph's last is filled to near the width (none ragged).
            for ln in par[:-1]:
                assert len(ln) >= 60, (command, ln)
    res = CliRunner().invoke(app, ["simulate", "--help"], env={"COLUMNS": "80"}, terminal_width=80)
    assert "…" not in res.output  # the --solution help used to be cut off
