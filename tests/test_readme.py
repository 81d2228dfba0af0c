"""The README stays true: its quick start is what CI runs, and its examples work."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from persimon.controllers import Status, solve
from persimon.scenario import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_quick_start_has_exactly_two_commands_and_ci_runs_the_second_verbatim() -> None:
    quick = README.split("## Quick start", 1)[1]
    first_block = re.search(r"```bash\n(.*?)```", quick, flags=re.S)
    assert first_block is not None
    commands = [line for line in first_block.group(1).splitlines() if line.strip()]
    assert len(commands) == 2
    assert commands[0].endswith("persimon demo")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert commands[1] in ci


def test_minimal_scenario_in_the_readme_solves_with_a_positive_margin() -> None:
    (block,) = _blocks("yaml")
    sol = solve(scenario_from_dict(yaml.safe_load(block)), "margin")
    assert sol.status is Status.OPTIMAL
    assert sol.stability_margin > 0


def test_every_documented_command_exists() -> None:
    from typer.main import get_command

    from persimon.cli import app

    names = set(get_command(app).commands)  # type: ignore[attr-defined]
    used = set(re.findall(r"^persimon (\w[\w-]*)", README, flags=re.M))
    assert used <= names, used - names
