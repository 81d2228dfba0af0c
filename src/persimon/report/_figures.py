"""The standard set of report figures, shared by ``persimon report`` and the demo."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["standard_figures"]


def standard_figures(
    scenario: Any,
    solution: Any,
    simulations: Mapping[str, Any] | None = None,
    *,
    zones: Any = None,
) -> dict[str, tuple[str, Any]]:
    """Every figure of a report, as ``{key: (caption, Figure)}``.

    Parameters
    ----------
    scenario : Scenario
    solution : Solution
    simulations : mapping of str to SimulationResult, optional
        In order: the first is taken as the optimal run, the second (if any) as the
        comparison; the surface, snapshot and max-field figures need at least one.
    zones : sequence of Zone, optional
        Drawn on the scenario map.

    Returns
    -------
    dict
        Keys ``scenario``, ``speed``, ``slack`` and, with simulations, ``surface``,
        ``snapshots``, ``max-field``.
    """
    from matplotlib.figure import Figure

    from persimon.plotting import (
        field_word,
        plot_field_snapshot,
        plot_field_surface,
        plot_max_field,
        plot_scenario,
        plot_slack,
        plot_speed_profile,
        robot_states,
    )

    what = field_word(scenario)  # "variance" for the Kalman field (theory §9)
    figures: dict[str, tuple[str, Any]] = {}
    figures["scenario"] = (
        "Scenario: production rate, paths and footprints",
        plot_scenario(scenario, zones=zones or None).ax.figure,
    )
    n = len(scenario.robots)
    fig = Figure(figsize=(11.0, 4.0 * n), layout="constrained")
    axes = fig.subplots(n, 2, width_ratios=[1.0, 1.4], squeeze=False)
    for r in range(n):
        plot_speed_profile(scenario, solution, r, (axes[r, 0], axes[r, 1]))
    figures["speed"] = (
        "Optimal speed along each path: the path coloured by speed, and v(s) with its limits",
        fig,
    )

    sims = list((simulations or {}).items())
    if sims:
        shown = sims[:2]
        top = max(float(np.max(s.final_field)) for _, s in shown)
        fig = Figure(figsize=(6.5 * len(shown), 5.4), layout="constrained")
        for k, (label, sim) in enumerate(shown):
            ax = fig.add_subplot(1, len(shown), k + 1, projection="3d", computed_zorder=False)
            pos = robot_states(scenario, sim, [sim.t_start + sim.duration])[0][0]
            plot_field_surface(
                scenario,
                sim.final_field,
                pos,
                ax,
                zmax=top,
                title=f"{label}: {what} at t = {sim.t_start + sim.duration:.0f} s",
            )
        figures["surface"] = (f"The {what} as a surface at the end of the run, on one scale",
                              fig)

        label, sim = sims[0]
        fig = Figure(figsize=(15.0, 4.8), layout="compressed")
        axes1 = fig.subplots(1, 3)
        if sim.snapshots is not None and len(sim.snapshot_times) >= 3:
            st = np.asarray(sim.snapshot_times, dtype=np.float64)
            idx = np.round(np.linspace(0, st.size - 1, 5)[1:4]).astype(int)
            fields = [np.asarray(sim.snapshots[i], dtype=np.float64) for i in idx]
            times = [float(st[i]) for i in idx]
        else:
            # Without snapshots only the end of the run is known exactly.
            fields = [np.asarray(sim.final_field, dtype=np.float64)]
            times = [sim.t_start + sim.duration]
            for ax in axes1[1:]:
                ax.set_visible(False)
        ref = max(float(np.max(f)) for f in fields)
        for ax, field, t in zip(axes1, fields, times, strict=False):
            pos, waiting = robot_states(scenario, sim, [t])
            plot_field_snapshot(
                scenario, field, pos[0], ax, time=t, waiting=waiting[0], reference=ref
            )
            ax.set_title(f"{label}, t = {t:.0f} s")
        figures["snapshots"] = (f"Snapshots: circle area proportional to the {what}", fig)

        second = sims[1][1] if len(sims) > 1 else None
        labels = (sims[0][0], sims[1][0] if len(sims) > 1 else "")
        figures["max-field"] = (
            f"Largest {what} value over time",
            plot_max_field(sims[0][1], second, labels=labels).ax.figure,
        )
    figures["slack"] = (
        "Tolerable production error per point; rings mark the binding points",
        plot_slack(scenario, solution).ax.figure,
    )
    return figures
