"""plot_max_field draws the simulations' own arrays; plot_slack the solution's slack."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from persimon.plotting import plot_max_field, plot_slack

from .conftest import render


def test_max_field_lines_are_the_simulated_max_field(simulations: Any) -> None:
    opt, con = simulations
    art = plot_max_field(opt, con)
    render(art.ax.figure)
    assert len(art.lines) == 2
    for line, sim in zip(art.lines, (opt, con), strict=True):
        x, y = line.get_data()
        np.testing.assert_array_equal(x, sim.times)
        np.testing.assert_array_equal(y, sim.max_field)
    assert "optimal" in art.lines[0].get_label()
    # The legend's peak is the run's exact peak_field (tracked at every event), not the
    # maximum of the samples, which it names separately when lower.
    assert f"(peak {opt.peak_field:.4g}" in art.lines[0].get_label()
    assert f"(peak {np.max(opt.max_field):.4g}" not in art.lines[0].get_label()
    assert f"samples reach {np.max(opt.max_field):.4g}" in art.lines[0].get_label()


def test_max_field_alone(simulations: Any) -> None:
    art = plot_max_field(simulations[0])
    assert len(art.lines) == 1


def test_slack_map_is_the_solution_slack_and_rings_the_binding_points(
    scenario: Any, solution: Any
) -> None:
    art = plot_slack(scenario, solution)
    render(art.ax.figure)
    # The colours are the slack, with differences from the margin below the solve's
    # verification tolerance (1e-6 relative; here far above the 1e-15 rounding) snapped to it.
    np.testing.assert_allclose(art.points.get_array(), solution.slack, rtol=0, atol=1e-6)
    assert art.binding is not None
    xy = np.asarray(scenario.points.xy)
    np.testing.assert_array_equal(art.binding.get_offsets(), xy[solution.binding])
    # Independent check of what "binding" means: those points have the smallest slack,
    # equal to the margin.
    np.testing.assert_allclose(
        solution.slack[solution.binding], solution.stability_margin, rtol=1e-6, atol=1e-9
    )
    assert f"{solution.stability_margin:.4g}" in art.ax.get_title()
    assert art.colorbar is not None
    assert art.colorbar.mappable.get_clim() == (
        pytest.approx(solution.slack.min()),
        pytest.approx(solution.slack.max()),
    )
