"""The end-of-run report: per robot, what happened against what was promised.

Every figure comes from the run itself (the agents' own summaries, the monitor's poses); the
promises from the plan: the worst-case time lost per lap (``worst_case_waiting`` on the run's
zone table and the motions the agents drive, with the braking and restart losses), the
tracking margin the zones were inflated for, and each pair's clearance.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = ["report_table", "robot_report"]


def robot_report(names: list[str], starts: Mapping[str, float], lengths: Mapping[str, float],
                 bounds: Mapping[str, float], summary: Mapping[str, Any],
                 agents: Mapping[str, Mapping[str, Any] | None],
                 exit_codes: Mapping[str, int | None], *,
                 losses_checked: bool = True) -> dict[str, Any]:
    """Per robot rows and the list of breaches (each a sentence naming robot and figure).

    Parameters
    ----------
    names : list of str
        Robots, in scenario order.
    starts, lengths : mapping of str to float
        Start arc length and path length (m) of every robot.
    bounds : mapping of str to float
        Worst-case time lost per lap (s).
    summary : mapping
        The monitor's summary (``min_separation``, ``peak_field``).
    agents : mapping of str to agent summary or None
        The last incarnation's summary of every agent.
    exit_codes : mapping of str to int or None
    losses_checked : bool
        False for adaptive runs: every re-plan changes the motions the bound was computed
        for, so the loss per lap is reported against the initial plan's bound, not checked.
    """
    sep = summary.get("min_separation", {})
    drift = summary.get("phase_drift") or {}
    rows: dict[str, Any] = {}
    breaches: list[str] = []
    for n in names:
        a = agents.get(n) or {}
        pairs = [(k, v) for k, v in sep.items() if n in k.split("-")
                 and v.get("distance") is not None]
        worst = min(pairs, key=lambda kv: kv[1]["distance"] - kv[1]["clearance"],
                    default=None)
        t_run = float(a.get("t", 0.0)) or math.nan
        lost = [float(x) for x in a.get("lap_lost", [])]
        row: dict[str, Any] = {
            "laps": (float(a["s"]) - starts[n]) / lengths[n] if "s" in a else None,
            "wait_time": a.get("wait_time"),
            "wait_share": (float(a["wait_time"]) / t_run
                           if "wait_time" in a and math.isfinite(t_run) else None),
            "max_lap_lost": max(lost) if lost else None,
            "lost_bound": float(bounds.get(n, 0.0)),
            "lost_checked": losses_checked,
            "max_tracking_error": a.get("max_tracking_error"),
            "tracking_margin": a.get("tracking_margin"),
            "min_separation": None if worst is None else worst[1]["distance"],
            "clearance": None if worst is None else worst[1]["clearance"],
            "closest": None if worst is None else worst[0],
            "exit_code": exit_codes.get(n),
            # Synchronised plans only: |s − s_plan(t)| modulo the lap (m), largest and last.
            "phase_drift": (drift[n]["max"] if n in drift else None),
            "final_phase_drift": (drift[n]["final"] if n in drift else None),
        }
        rows[n] = row
        if (losses_checked and row["max_lap_lost"] is not None
                and row["max_lap_lost"] > row["lost_bound"] + 1e-9):
            breaches.append(f"{n}: lost {row['max_lap_lost']:.3f} s in one lap, more than the "
                            f"worst case {row['lost_bound']:.3f} s")
        if (row["max_tracking_error"] is not None and row["tracking_margin"] is not None
                and row["max_tracking_error"] > row["tracking_margin"]):
            breaches.append(f"{n}: tracking error {row['max_tracking_error']:.3f} m exceeds "
                            f"the zone margin {row['tracking_margin']:.3f} m")
        if row["min_separation"] is not None and row["min_separation"] < row["clearance"]:
            breaches.append(f"{n}: came within {row['min_separation']:.3f} m of another robot "
                            f"({row['closest']}), closer than the clearance "
                            f"{row['clearance']:.3f} m")
        if row["exit_code"] not in (0, None):
            breaches.append(f"{n}: agent exited with status {row['exit_code']}")
        if not a:
            breaches.append(f"{n}: no summary from the agent")
    return {"robots": rows, "breaches": breaches}


def report_table(report: Mapping[str, Any], peak_field: float) -> Any:
    """A rich table of :func:`robot_report`; every breached figure in red."""
    from rich.table import Table

    def num(v: Any, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    t = Table(title=f"persimon run — peak field {peak_field:.6g}")
    drift = any(r.get("phase_drift") is not None for r in report["robots"].values())
    for col in ("robot", "laps", "waiting s (%)", "max loss/lap / bound s",
                "track err / margin m", "min sep / clearance m",
                *(("phase drift max / final m",) if drift else ())):
        t.add_column(col)
    for n, r in report["robots"].items():
        lost_bad = (r.get("lost_checked", True) and r["max_lap_lost"] is not None
                    and r["max_lap_lost"] > r["lost_bound"] + 1e-9)
        err_bad = (r["max_tracking_error"] is not None and r["tracking_margin"] is not None
                   and r["max_tracking_error"] > r["tracking_margin"])
        sep_bad = r["min_separation"] is not None and r["min_separation"] < r["clearance"]

        def mark(text: str, bad: bool) -> str:
            return f"[red]{text}[/red]" if bad else text

        share = "" if r["wait_share"] is None else f" ({100 * r['wait_share']:.1f})"
        t.add_row(
            mark(n, r["exit_code"] not in (0, None)),
            num(r["laps"], ".2f"),
            num(r["wait_time"], ".2f") + share,
            mark(f"{num(r['max_lap_lost'], '.3f')} / {r['lost_bound']:.3f}"
                 + ("" if r.get("lost_checked", True) else " (initial plan)"), lost_bad),
            mark(f"{num(r['max_tracking_error'], '.4f')} / {num(r['tracking_margin'], '.3f')}",
                 err_bad),
            mark(f"{num(r['min_separation'], '.3f')} / {num(r['clearance'], '.3f')}", sep_bad),
            *((f"{num(r.get('phase_drift'), '.3f')} / "
               f"{num(r.get('final_phase_drift'), '+.3f')}",) if drift else ()),
        )
    return t
