"""``persimon run --adaptive``: every agent process learns from its own observations and
re-plans its own controller, through the runner (real processes over loopback)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from persimon.controllers import solve, write_solution
from persimon.runtime import read_log
from persimon.scenario import scenario_from_dict

from .test_estimator import OWN, TWO


def _files(tmp_path: Path) -> tuple[Path, Path]:
    scen, sol = tmp_path / "two.yaml", tmp_path / "sol.json"
    scen.write_text(yaml.safe_dump(TWO))
    write_solution(solve(scenario_from_dict(TWO)), sol)
    return scen, sol


@pytest.mark.network
@pytest.mark.timeout(240)
def test_run_adaptive_agents_learn_their_own_points(tmp_path: Path) -> None:
    scen, sol = _files(tmp_path)
    log = tmp_path / "run.jsonl"
    p = subprocess.run([sys.executable, "-m", "persimon", "run", str(scen), "--solution",
                        str(sol), "--duration", "130", "--speedup", "20", "--log", str(log),
                        "--no-live", "--adaptive", "--prior", "scale:0.8",
                        "--replan-every", "1"], capture_output=True, text=True, timeout=220)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "adaptive west: " in p.stdout
    assert "adaptive east: " in p.stdout
    assert "(initial plan)" in p.stdout  # the loss bound is the initial plan's, not checked
    [summary] = [r for r in read_log(log) if r["type"] == "summary"]
    p_true = np.asarray(TWO["points"]["production"])  # type: ignore[index]
    for name in ("west", "east"):
        ad = summary["agents"][name]["adaptive"]
        est = np.asarray(ad["estimates"][-1])
        # Noise-free: exact at its own points (observed from its second lap), prior elsewhere.
        np.testing.assert_allclose(est[OWN[name]], p_true[OWN[name]], rtol=1e-9)
        others = np.setdiff1d(np.arange(p_true.size), OWN[name])
        np.testing.assert_array_equal(est[others], 0.8 * p_true[others])
        assert len(ad["replans"]) >= 2
        assert any("applied_at" in r for r in ad["replans"])
        assert summary["robots"][name]["lost_checked"] is False
    assert summary["breaches"] == []


@pytest.mark.timeout(60)
@pytest.mark.parametrize(("args", "message"), [
    (["--prior", "scale:0.8"], "--prior scale:0.8 needs --adaptive"),
    (["--adaptive"], "--adaptive needs --prior scale:K or a file"),
    (["--adaptive", "--prior", "scale:0.8", "--replan-every", "0"], "--replan-every must be"),
    (["--adaptive", "--prior", "nowhere.csv"], "--prior"),
])
def test_run_adaptive_bad_options_exit_2_before_any_process(
    tmp_path: Path, args: list[str], message: str
) -> None:
    scen, sol = _files(tmp_path)
    log = tmp_path / "run.jsonl"
    p = subprocess.run([sys.executable, "-m", "persimon", "run", str(scen), "--solution",
                        str(sol), "--duration", "10", "--log", str(log), "--no-live", *args],
                       capture_output=True, text=True, timeout=50)
    assert p.returncode == 2, p.stdout + p.stderr
    assert p.stderr.startswith(f"persimon: error: {message}"), p.stderr
    assert p.stderr.count("\n") == 1
    assert not log.exists()
