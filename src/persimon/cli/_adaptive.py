"""``persimon simulate --adaptive``: learn the production rate on line and re-plan."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import typer

from persimon._io import check_writable
from persimon.errors import InputError

__all__ = ["run_adaptive"]


def run_adaptive(
    scenario: Path,
    solution: Path | None,
    duration: float,
    output: Path,
    *,
    adaptive: bool,
    prior: str | None,
    replan_every: float,
    noise: float,
    forgetting: float,
    seed: int | None,
    true_production: str | None,
    initial_field: str,
    distributed: bool,
    conflicting: dict[str, bool],
    warm_start: bool = False,
) -> None:
    """Validate the adaptive options, run :func:`persimon.sim.simulate_adaptive`, write."""
    from persimon.cli._checks import check_adaptive
    from persimon.cli._simulate import parse_per_point, parse_true_production
    from persimon.scenario import load_scenario
    from persimon.sim import simulate_adaptive, write_simulation
    from persimon.sim._adaptive import parse_prior

    prior = check_adaptive(adaptive, prior, "only adaptive robots estimate and re-plan",
                   without=(f"--prior {prior}" if prior is not None else
                            "--distributed" if distributed else "--warm-start"))
    if solution is not None:
        msg = (
            "--adaptive plans its own controllers from --prior and re-plans them on line; "
            "drop --solution"
        )
        raise InputError(msg)
    bad = [k for k, v in conflicting.items() if v]
    if bad:
        msg = f"{', '.join(bad)} cannot be combined with --adaptive"
        raise InputError(msg)
    if not (np.isfinite(forgetting) and 0 < forgetting <= 1):
        msg = f"--forgetting must be in (0, 1] (got {forgetting})"
        raise InputError(msg)
    sc = load_scenario(scenario)
    design = np.asarray(sc.points.production)
    n = design.size
    if prior.startswith("scale:"):
        p0 = parse_prior(prior, design)
    else:
        from persimon.cli._simulate import _read_values

        p0 = parse_prior(_read_values(Path(prior), n, "prior"), design)
    z0 = parse_per_point(initial_field, n, "initial-field")
    p_true = None if true_production is None else parse_true_production(true_production, design)
    res = simulate_adaptive(
        sc, p0, duration, replan_every=replan_every, true_production=p_true, noise=noise,
        forgetting=forgetting, seed=seed, initial_field=z0, distributed=distributed,
        warm_start=warm_start,
    )
    check_writable(output.parent, "output folder")
    write_simulation(output, res)
    md: dict[str, Any] = res.metadata["adaptive"]
    last = md["replans"][-1]
    truth = design if p_true is None else p_true
    err = np.abs(np.asarray(md["estimates"][-1]) - truth)  # (N,) or (R, N) distributed
    typer.echo(
        f"adaptive: {len(md['replans']) - 1} re-plans over {duration:g} s; peak field "
        f"{res.peak_field:.6g}; last controller's true margin {last['margin_true']:.6g} "
        f"(expected {last['margin_estimated']:.6g} under the estimate); max |p̂ − p| "
        f"{float(err.max()):.3g}; wrote {output}"
    )
