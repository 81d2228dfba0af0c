"""The self-contained HTML report: scenario, solution table, figures and an animation player."""

from persimon.report._figures import standard_figures
from persimon.report._html import ReportFigure, render_report, write_report

__all__ = ["ReportFigure", "render_report", "standard_figures", "write_report"]
