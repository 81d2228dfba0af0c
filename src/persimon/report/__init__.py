"""The self-contained HTML report: scenario, solution table, figures and an animation player."""

from persimon.report._figures import standard_figures
from persimon.report._html import ReportFigure, render_report, write_report
from persimon.report._runs import (
    RunFacts,
    constant_speed_comparison,
    run_facts,
    waiting_per_lap,
    waiting_warning,
)

__all__ = [
    "ReportFigure",
    "RunFacts",
    "constant_speed_comparison",
    "render_report",
    "run_facts",
    "standard_figures",
    "waiting_per_lap",
    "waiting_warning",
    "write_report",
]
