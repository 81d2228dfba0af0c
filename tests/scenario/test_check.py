"""check_coverable: what no controller can fix is found before any optimisation."""

from __future__ import annotations

import json
from typing import Any

import pytest

from persimon.errors import InfeasibleError, exit_code_for
from persimon.scenario import check_coverable, scenario_from_dict

# The minimal document's square loop runs along y = ±1 for x in [-1, 5] with footprint 1.5,
# so every point with |y| <= 0.5 and x in [-1, 5] is within 1.5 of the path; (100, 0) is not.


def _check(doc: dict[str, Any]) -> InfeasibleError:
    with pytest.raises(InfeasibleError) as info:
        check_coverable(scenario_from_dict(doc))
    assert exit_code_for(info.value) == 3
    assert "\n" not in str(info.value)
    return info.value


def test_feasible_scenario_passes(doc: dict[str, Any]) -> None:
    assert check_coverable(scenario_from_dict(doc)) is None


def test_uncovered_point_with_production(doc: dict[str, Any]) -> None:
    doc["points"]["xy"].append([100.0, 0.0])
    err = _check(doc)
    assert "points[3] (100, 0) has production 0.1 but no robot ever covers it" in str(err)
    assert err.points == (3,)


def test_uncovered_point_without_production_is_fine(doc: dict[str, Any]) -> None:
    doc["points"]["xy"].append([100.0, 0.0])
    doc["points"]["production"] = [0.1, 0.1, 0.1, 0.0]
    check_coverable(scenario_from_dict(doc))


def test_single_robot_consumption_not_above_production(doc: dict[str, Any]) -> None:
    doc["robots"][0]["consumption"] = [2.0, 0.1, 0.05]
    err = _check(doc)
    text = str(err)
    # c = p (point 1) is not enough either: the robot cannot cover it all the time.
    assert (
        "points[1] (2, 0) is covered only by robot 'r1', whose consumption 0.1 is not above "
        "its production 0.1"
    ) in text
    assert "points[2] (4, 0) is covered only by robot 'r1', whose consumption 0.05" in text
    assert text.startswith("no speed controller can keep the field bounded at 2 points: ")
    assert err.points == (1, 2)


def test_two_robots_whose_total_is_too_small(doc: dict[str, Any]) -> None:
    r2 = json.loads(json.dumps(doc["robots"][0]))
    r2["name"] = "r2"
    doc["robots"].append(r2)
    doc["robots"][0]["consumption"] = 0.04
    doc["robots"][1]["consumption"] = 0.05
    # 0.04 + 0.05 = 0.09 <= 0.1 at every point.
    err = _check(doc)
    assert (
        "points[0] (0, 0) is covered by robots 'r1', 'r2', whose total consumption 0.09 is "
        "not above its production 0.1"
    ) in str(err)
    assert err.points == (0, 1, 2)


def test_two_robots_together_suffice(doc: dict[str, Any]) -> None:
    r2 = json.loads(json.dumps(doc["robots"][0]))
    r2["name"] = "r2"
    doc["robots"].append(r2)
    doc["robots"][0]["consumption"] = 0.06
    doc["robots"][1]["consumption"] = 0.06
    check_coverable(scenario_from_dict(doc))  # 0.12 > 0.1: a controller may exist


def test_message_is_capped_but_every_index_is_kept(doc: dict[str, Any]) -> None:
    doc["points"]["xy"] += [[100.0 + k, 0.0] for k in range(15)]
    err = _check(doc)
    text = str(err)
    assert "at 15 points" in text
    assert "points[12] (109, 0)" in text
    assert "points[13] (110, 0)" not in text
    assert "; and 5 more" in text
    assert err.points == tuple(range(3, 18))
