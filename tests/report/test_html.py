"""The report file: self-contained, with the solution's numbers and every figure."""

from __future__ import annotations

import base64
import html
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from persimon.errors import InputError
from persimon.report import render_report, write_report


def _data(text: str) -> dict[str, Any]:
    m = re.search(r'<script type="application/json" id="persimon-data">(.*?)</script>', text, re.S)
    assert m is not None
    return json.loads(m.group(1))


def test_report_is_self_contained(report_file: Path) -> None:
    text = report_file.read_text(encoding="utf-8")
    # No resource is fetched from anywhere: every src/href/url() is a data URI or a fragment.
    refs = re.findall(r'(?:src|href)\s*=\s*["\']([^"\']*)', text)
    refs += re.findall(r"url\(\s*['\"]?([^'\")]*)", text)
    assert refs, "the report has no images at all"
    assert all(r.startswith(("data:", "#")) for r in refs), [r[:40] for r in refs]
    assert "<link" not in text
    assert not re.search(r"<script[^>]*\bsrc=", text)


def test_report_carries_the_solution_numbers(built: Any, report_file: Path) -> None:
    text = report_file.read_text(encoding="utf-8")
    data = _data(text)
    sol = built.solution
    assert data["margin"]["optimal"] == sol.stability_margin
    assert data["margin"]["constant"] == sol.constant_speed.stability_margin
    assert data["periods"] == {r.name: r.period for r in sol.robots}
    # The solution table shows the margin and each period, optimal and at max speed.
    table = re.search(r'<table id="solution-table">.*?</table>', text, re.S)
    assert table is not None
    assert f"{sol.stability_margin:.4g}" in table.group(0)
    assert f"{sol.constant_speed.stability_margin:.4g}" in table.group(0)
    periods = re.search(r'<table id="periods-table">.*?</table>', text, re.S)
    assert periods is not None
    for r, rob in enumerate(sol.robots):
        assert (
            f"<td>{rob.name}</td><td>{rob.period:.4g}</td>"
            f"<td>{sol.constant_speed.periods[r]:.4g}</td>" in periods.group(0)
        )
    assert '<figure id="stability-margin"' in text
    assert '<div id="animation-player"' in text


def test_every_figure_and_frame_is_an_embedded_png(built: Any, report_file: Path) -> None:
    text = report_file.read_text(encoding="utf-8")
    for key in built.figures:
        m = re.search(
            rf'<figure id="figure-{re.escape(key)}"(?: class="wide")?><img alt="[^"]*" '
            r'src="data:image/png;base64,([^"]+)"',
            text,
        )
        assert m is not None, key
        png = base64.b64decode(m.group(1))
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        # Multi-panel figures (wider than 900 px) span the whole row.
        wide = int.from_bytes(png[16:20], "big") > 900
        assert (f'id="figure-{key}" class="wide"' in text) == wide
    frames = _data(text)["animation"]["frames"]
    assert len(frames) == len(built.frames) == 9
    assert all(base64.b64decode(f)[:8] == b"\x89PNG\r\n\x1a\n" for f in frames)
    np.testing.assert_allclose(_data(text)["animation"]["times"], built.frames.times)


def test_text_is_escaped(built: Any) -> None:
    text = render_report(built.scenario, built.solution, title="<b>&</b>")
    assert f"<title>{html.escape('<b>&</b>')}</title>" in text
    # JSON in the page cannot close its own script element.
    assert "</script>" not in _data(text).__repr__()


def test_mismatched_solution_is_refused_and_nothing_written(built: Any, tmp_path: Path) -> None:
    from persimon.scenario import scenario_from_dict

    from .conftest import SCENARIO

    one = scenario_from_dict({**SCENARIO, "robots": SCENARIO["robots"][:1]})
    out = tmp_path / "r.html"
    with pytest.raises(InputError, match="the solution has 2 robots but the scenario has 1"):
        write_report(out, one, built.solution)
    assert not out.exists()


def test_report_without_simulations_has_an_empty_player(built: Any) -> None:
    text = render_report(built.scenario, built.solution)
    assert '<div id="animation-player"' in text
    assert _data(text)["animation"]["frames"] == []
    assert "No simulation was given" in text


def test_solution_without_constant_speed_comparison_recomputes_it(built: Any) -> None:
    """A solution read from a file has no comparison; the report recomputes it, never n/a."""
    import dataclasses

    bare = dataclasses.replace(built.solution, constant_speed=None)
    text = render_report(built.scenario, bare)
    want = built.solution.constant_speed  # written by solve, by its own code path
    assert _data(text)["margin"]["constant"] == pytest.approx(want.stability_margin, rel=1e-12)
    table = re.search(r'<table id="periods-table">.*?</table>', text, re.S)
    assert table is not None
    assert "n/a" not in table.group(0)
    for r, rob in enumerate(bare.robots):
        # Period at max speed of a circle of radius 0.6 m (polyline, tolerance 1 mm): about
        # 2 pi 0.6 / v_max; the exact polyline length is the scenario's.
        L = built.scenario.robots[r].path.length
        v = float(built.scenario.robots[r].speed.v_max[0])
        assert abs(L - 2 * np.pi * 0.6) < 0.01
        assert f"<td>{rob.name}</td><td>{rob.period:.4g}</td><td>{L / v:.4g}</td>" in table.group(0)


def test_avoidance_plan_read_from_a_file_reports_guaranteed_figures(tmp_path: Path) -> None:
    """A plan made with --avoid-collisions, read back from its file: the report's margin and
    its constant-speed comparison are the *guaranteed* ones solve wrote (each with its own
    worst-case waiting), labelled so, with the waiting per lap shown."""
    from persimon.avoidance._margin import plan_with_avoidance
    from persimon.controllers import load_solution, write_solution
    from persimon.scenario import scenario_from_dict

    doc = {
        "points": {"xy": [[0.0, -20.0], [10.0, -12.0]], "production": 0.01},
        "robots": [
            {"name": "a", "path": {"waypoints": [[-10, 0], [10, 0], [10, -20], [-10, -20]]},
             "footprint": {"radius": 1.0}, "consumption": 1.0, "speed": {"min": 0.5, "max": 1.0}},
            {"name": "b", "path": {"waypoints": [[0, -5], [0, 5], [20, 5], [20, -5]]},
             "footprint": {"radius": 1.0}, "consumption": 1.0, "speed": {"min": 0.5, "max": 1.0}},
        ],
    }
    sc = scenario_from_dict(doc)
    sol, waiting = plan_with_avoidance(sc)
    write_solution(sol, tmp_path / "s.json")
    loaded = load_solution(tmp_path / "s.json", sc)
    text = render_report(sc, loaded)
    data = _data(text)
    assert data["margin"]["optimal"] == pytest.approx(sol.stability_margin, rel=1e-9)
    assert sol.constant_speed is not None
    assert data["margin"]["constant"] == pytest.approx(sol.constant_speed.stability_margin,
                                                       rel=1e-9)
    assert "guaranteed stability margin B" in text
    assert "worst-case waiting per lap (s)" in text
    for name, w in waiting.items():
        assert f"{name} {w:.4g}" in text
