"""The self-contained HTML report: tables, embedded figures, margin figure, animation player.

The page is one file with no external resources: CSS and JavaScript are inlined from the
package's ``report.css`` and ``player.js``, figures are base64 PNG data URIs and the animation
is a list of base64 PNG frames that a small inline script plays (play/pause, slider). The
numbers the scripts need travel in one ``application/json`` block, so the page works from
``file://`` with networking disabled.
"""

from __future__ import annotations

import base64
import html
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon._io import atomic_write, to_jsonable
from persimon.errors import InputError

__all__ = ["ReportFigure", "render_report", "write_report"]

MARGIN_UNIT = "field units/s"


@dataclass(frozen=True)
class ReportFigure:
    """One figure of the report: PNG bytes, a caption and an HTML id."""

    key: str
    caption: str
    png: bytes


def _resource(name: str) -> str:
    return resources.files("persimon.report").joinpath(name).read_text(encoding="utf-8")


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _num(x: Any, digits: int = 4) -> str:
    if x is None:
        return "n/a"
    f = float(x)
    if not np.isfinite(f):
        return "n/a"
    return f"{f:.{digits}g}"


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]], *, html_id: str = "") -> str:
    hid = f' id="{_e(html_id)}"' if html_id else ""
    th = "".join(f"<th>{_e(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table{hid}><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


def _scenario_section(scenario: Any) -> str:
    xy = np.asarray(scenario.points.xy, dtype=np.float64)
    p = np.asarray(scenario.points.production, dtype=np.float64)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    facts = _table(
        ["quantity", "value"],
        [
            ["points", f"{xy.shape[0]}"],
            ["region (m)", f"x {lo[0]:.3g}..{hi[0]:.3g}, y {lo[1]:.3g}..{hi[1]:.3g}"],
            [
                "production (field units/s)",
                f"min {p.min():.4g}, mean {p.mean():.4g}, max {p.max():.4g}",
            ],
            ["robots", f"{len(scenario.robots)}"],
        ],
        html_id="scenario-summary",
    )
    rows = []
    for robot in scenario.robots:
        c = np.asarray(robot.consumption, dtype=np.float64)
        rows.append(
            [
                robot.name,
                _num(robot.path.length),
                _num(robot.footprint_radius),
                _num(float(c.mean())),
                f"{_num(float(np.min(robot.speed.v_min)))}..{_num(float(np.max(robot.speed.v_max)))}",
            ]
        )
    robots = _table(
        [
            "robot",
            "path length (m)",
            "footprint radius (m)",
            "consumption (field units/s)",
            "speed limits (m/s)",
        ],
        rows,
        html_id="robots-table",
    )
    return f'<section id="scenario"><h2>Scenario</h2>{facts}{robots}</section>'


def _solution_section(solution: Any, cs: Any, sync: Any = None) -> str:
    from persimon.report._runs import planned_waiting

    status = getattr(solution, "status", None)
    status_text = getattr(status, "value", status)
    waiting = planned_waiting(solution)
    summary_rows = [
        ["objective", getattr(solution, "objective", "margin"), ""],
        ["status", str(status_text), ""],
        [
            f"{'guaranteed ' if waiting else ''}stability margin B ({MARGIN_UNIT})",
            _num(solution.stability_margin),
            _num(None if cs is None else cs.stability_margin),
        ],
    ]
    if waiting:
        summary_rows.append([
            "worst-case waiting per lap (s)",
            ", ".join(f"{k} {_num(v)}" for k, v in waiting.items()),
            "its own",
        ])
    pmf = getattr(solution, "predicted_max_field", None)
    if (pmf is not None or (cs is not None and cs.predicted_max_field is not None)
            or sync is not None):
        summary_rows.append(
            [
                "certified steady-state peak variance"
                if getattr(solution, "objective", "") == "variance" else "predicted peak field",
                _num(pmf),
                _num(None if cs is None else cs.predicted_max_field),
            ]
        )
    slack = np.asarray(solution.slack, dtype=np.float64)
    summary_rows.append(["binding points", str(len(np.asarray(solution.binding).ravel())), ""])
    summary_rows.append(
        ["slack range (field units/s)", f"{_num(slack.min())}..{_num(slack.max())}", ""]
    )
    head = ["", "optimal", "constant max speed"]
    if sync is not None:
        # The synchronised plan (theory §12): its own objective, status and certified peak.
        head.append("synchronised")
        ss = np.asarray(sync.slack, dtype=np.float64)
        third = [
            getattr(sync, "objective", "minmax"),
            str(getattr(sync.status, "value", sync.status)),
            _num(sync.stability_margin),
            *(["none (conflict-free)"] if waiting else []),
            _num(getattr(sync, "predicted_max_field", None)),
            str(len(np.asarray(sync.binding).ravel())),
            f"{_num(ss.min())}..{_num(ss.max())}",
        ]
        summary_rows = [[*row, x] for row, x in zip(summary_rows, third, strict=True)]
        summary_rows.append(["common period (s)", "", "", _num(sync.period)])
    summary = _table(head, summary_rows, html_id="solution-table")
    rows = []
    for r, rob in enumerate(solution.robots):
        prof = rob.profile
        const_T = "n/a" if cs is None else _num(np.asarray(cs.periods)[r])
        rows.append(
            [
                rob.name,
                _num(rob.period),
                const_T,
                _num(float(np.min(prof.speed))),
                _num(float(np.max(prof.speed))),
                str(len(prof.speed)),
            ]
        )
        if sync is not None:
            sr = sync.robots[r]
            rows[-1].append(f"{_num(sr.period)} ({sr.laps_per_period} per {_num(sync.period)} s)")
    robots = _table(
        [
            "robot",
            "period T (s)",
            "period at max speed (s)",
            "min speed (m/s)",
            "max speed (m/s)",
            "cells",
            *(["synchronised period (s)"] if sync is not None else []),
        ],
        rows,
        html_id="periods-table",
    )
    guaranteed = (
        " Guaranteed with each controller's own worst-case stop-and-go waiting per lap at the "
        "collision zones (the plan was made with --avoid-collisions)."
        if waiting
        else ""
    )
    margin_fig = (
        '<figure id="stability-margin" aria-live="polite">'
        "<figcaption>Stability margin: the largest uniform production error the controller "
        "tolerates (theory §2), optimal speeds against every robot at its maximum speed."
        f"{_e(guaranteed)}</figcaption></figure>"
    )
    return f'<section id="solution"><h2>Solution</h2>{margin_fig}{summary}{robots}</section>'


def _simulation_section(
    scenario: Any, simulations: Mapping[str, Any], profiles: Any = None
) -> str:
    if not simulations:
        return ""
    from persimon.plotting import field_word
    from persimon.report._runs import run_facts

    what = field_word(scenario)

    rows = []
    facts = {}
    for name, sim in simulations.items():
        final = np.asarray(sim.final_field, dtype=np.float64)
        f = facts[name] = run_facts(scenario, sim)
        laps = ", ".join(f"{r} {v:.1f}" for r, v in f.laps.items())
        stops = ", ".join(
            f"{r} {f.stops[r]} ({f.waiting_share[r]:.1%})" for r in f.laps
        )
        dist = ", ".join(f"{a}–{b} {d:.3g}" for (a, b), d in f.min_distance.items()) or "n/a"
        rows.append(
            [
                name,
                _num(sim.duration),
                _num(sim.peak_field),
                _num(float(final.max())),
                _num(float(final.mean())),
                laps,
                stops,
                dist,
            ]
        )
    table = _table(
        [
            "simulation",
            "duration (s)",
            f"peak {what}",
            f"final max {what}",
            f"final mean {what}",
            "laps driven",
            "stops (share of time waiting)",
            "min distance (m)",
        ],
        rows,
        html_id="simulation-table",
    )
    warning = ""
    if profiles is not None:
        from persimon.report._runs import waiting_warning

        name, first = next(iter(simulations.items()))
        text = waiting_warning(scenario, profiles, first)
        if text:
            warning = f'<p class="warning" id="plan-warning">Warning ({_e(name)}): {_e(text)}.</p>'
    return f'<section id="simulations"><h2>Simulations</h2>{warning}{table}</section>'


def _figures_section(figures: Sequence[ReportFigure]) -> str:
    if not figures:
        return ""
    items = []
    for f in figures:
        b64 = base64.b64encode(f.png).decode("ascii")
        # Figures drawn wide (several panels) span the whole grid row so their text stays
        # legible; the PNG width is in its IHDR chunk, big-endian at bytes 16..20.
        wide = f.png[:8] == b"\x89PNG\r\n\x1a\n" and int.from_bytes(f.png[16:20], "big") > 900
        cls = ' class="wide"' if wide else ""
        items.append(
            f'<figure id="figure-{_e(f.key)}"{cls}><img alt="{_e(f.caption)}" '
            f'src="data:image/png;base64,{b64}"><figcaption>{_e(f.caption)}</figcaption></figure>'
        )
    grid = f'<div class="figures">{"".join(items)}</div>'
    return f'<section id="figures"><h2>Figures</h2>{grid}</section>'


def _animation_section(frames: Sequence[bytes]) -> str:
    note = "" if frames else '<p class="muted">No simulation was given, so no animation.</p>'
    return (
        '<section id="animation"><h2>Animation</h2>'
        '<div id="animation-player" role="region" aria-label="animation player"></div>'
        f"{note}</section>"
    )


def _as_figures(figures: Mapping[str, Any] | Sequence[ReportFigure] | None) -> list[ReportFigure]:
    if figures is None:
        return []
    if isinstance(figures, Mapping):
        from persimon.plotting import figure_to_png

        out = []
        for key, value in figures.items():
            caption, fig = value if isinstance(value, tuple) else (str(key), value)
            png = fig if isinstance(fig, bytes | bytearray) else figure_to_png(fig)
            out.append(ReportFigure(str(key), str(caption), bytes(png)))
        return out
    return list(figures)


def render_report(
    scenario: Any,
    solution: Any,
    simulations: Mapping[str, Any] | None = None,
    *,
    figures: Mapping[str, Any] | Sequence[ReportFigure] | None = None,
    frames: Sequence[bytes] = (),
    frame_times: Sequence[float] | NDArray[np.float64] = (),
    fps: float = 10.0,
    title: str = "persimon report",
    subtitle: str = "",
    synchronised: Any = None,
) -> str:
    """The report as one HTML string (see :func:`write_report` for the parameters)."""
    if len(solution.robots) != len(scenario.robots):
        msg = (
            f"the solution has {len(solution.robots)} robots but the scenario has "
            f"{len(scenario.robots)}; pass the solution of the same scenario"
        )
        raise InputError(msg)
    if len(frame_times) and len(frame_times) != len(frames):
        msg = f"frame_times must have one time per frame, {len(frames)} (got {len(frame_times)})"
        raise InputError(msg)
    if synchronised is not None and len(synchronised.robots) != len(scenario.robots):
        msg = (
            f"the synchronised solution has {len(synchronised.robots)} robots but the scenario "
            f"has {len(scenario.robots)}; pass the solution of the same scenario"
        )
        raise InputError(msg)
    sims = dict(simulations or {})
    figs = _as_figures(figures)
    cs = getattr(solution, "constant_speed", None)
    if cs is None:
        # A solution read from a file carries only the speeds; recompute the comparison.
        from persimon.report._runs import constant_speed_comparison, planned_waiting

        cs = constant_speed_comparison(scenario, with_waiting=bool(planned_waiting(solution)))
    data = {
        "margin": {
            "optimal": float(solution.stability_margin),
            "constant": None if cs is None else float(cs.stability_margin),
            "synchronised": (None if synchronised is None
                             else float(synchronised.stability_margin)),
            "unit": MARGIN_UNIT,
        },
        "periods": {r.name: float(r.period) for r in solution.robots},
        "animation": {
            "fps": float(fps),
            "times": [float(t) for t in frame_times],
            "frames": [base64.b64encode(f).decode("ascii") for f in frames],
        },
    }
    # "</" inside a <script> block would end it early; JSON allows the escaped form.
    data_text = json.dumps(to_jsonable(data), allow_nan=False).replace("</", "<\\/")
    body = "\n".join(
        s
        for s in (
            _scenario_section(scenario),
            _solution_section(solution, cs, synchronised),
            _simulation_section(scenario, sims, [r.profile for r in solution.robots]),
            _figures_section(figs),
            _animation_section(frames),
        )
        if s
    )
    from persimon import __version__

    page = _resource("report.html")
    subtitle = subtitle or (
        f"{len(scenario.points.xy)} points, {len(scenario.robots)} robots; "
        f"stability margin {_num(solution.stability_margin)} {MARGIN_UNIT}"
    )
    # Substitute the data and code last so their text is never searched for placeholders.
    for key, value in (
        ("@TITLE@", _e(title)),
        ("@SUBTITLE@", _e(subtitle)),
        ("@VERSION@", _e(__version__)),
        ("@CSS@", _resource("report.css")),
        ("@BODY@", body),
    ):
        page = page.replace(key, value)
    head, _, tail = page.partition("@DATA@")
    tail_head, _, tail_tail = tail.partition("@JS@")
    return head + data_text + tail_head + _resource("player.js") + tail_tail


def write_report(
    path: str | os.PathLike[str],
    scenario: Any,
    solution: Any,
    simulations: Mapping[str, Any] | None = None,
    *,
    figures: Mapping[str, Any] | Sequence[ReportFigure] | None = None,
    frames: Sequence[bytes] = (),
    frame_times: Sequence[float] | NDArray[np.float64] = (),
    fps: float = 10.0,
    title: str = "persimon report",
    subtitle: str = "",
    synchronised: Any = None,
) -> Path:
    """Write the self-contained HTML report atomically.

    Parameters
    ----------
    path : path-like
        Output file (``.html``); nothing is written if anything fails.
    scenario : Scenario
    solution : Solution
        Its margin, periods and constant-speed comparison fill the solution table and the
        margin figure (``id="stability-margin"``).
    simulations : mapping of str to SimulationResult, optional
        Named simulations (e.g. ``{"optimal": ..., "constant": ...}``) for the table.
    figures : mapping or sequence of ReportFigure, optional
        ``{key: Figure | PNG bytes | (caption, Figure | bytes)}``, embedded as PNG data URIs.
    frames : sequence of bytes
        PNG frames of the animation (see :func:`persimon.plotting.render_frames`), played by
        the inline player (``id="animation-player"``).
    frame_times : sequence of float
        Simulation time of each frame (s).
    fps : float
        Playback rate of the player.
    title, subtitle : str
    synchronised : Solution, optional
        A synchronised plan of the same scenario (theory §12), shown as a third column
        "synchronised" beside the optimal and the constant-speed figures (its margin,
        certified peak, common period and laps per period); its run goes into
        ``simulations`` like any other, so its waits and peak are in the simulation table.

    Returns
    -------
    Path
        The written file.
    """
    text = render_report(
        scenario,
        solution,
        simulations,
        figures=figures,
        frames=frames,
        frame_times=frame_times,
        fps=fps,
        title=title,
        subtitle=subtitle,
        synchronised=synchronised,
    )

    def write(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return atomic_write(path, write)
