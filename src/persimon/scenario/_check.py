"""Infeasibility that no controller can fix, found before any optimisation (theory §2)."""

from __future__ import annotations

import numpy as np

from persimon.errors import InfeasibleError
from persimon.scenario._model import Scenario

__all__ = ["check_coverable"]

#: How many points a message lists before "and K more".
MAX_LISTED = 10


def check_coverable(scenario: Scenario) -> None:
    """Raise :class:`~persimon.errors.InfeasibleError` if some point can never be kept bounded.

    Two necessary conditions of theory §2, checked from the coverage arcs alone:

    * a point with production ``p > 0`` must be covered by at least one robot;
    * the consumption of the robots covering a point must add up to more than its production
      (for a point covered by one robot only: ``c > p``), because each robot covers it at most
      all of the time.

    Points with ``p = 0`` never accumulate field and are never reported.

    Raises
    ------
    InfeasibleError
        Naming each bad point as ``points[i] (x, y)`` (the first ten in the message, all of
        them in ``.points``). CLI exit status 3.
    """
    pts = scenario.points
    p = pts.production
    covered = np.array([arcs.counts() > 0 for arcs in scenario.coverage()], dtype=bool)
    covered = covered.reshape(len(scenario.robots), len(pts))
    consumption = np.array([r.consumption for r in scenario.robots]).reshape(covered.shape)
    total = np.where(covered, consumption, 0.0).sum(axis=0)
    n_cover = covered.sum(axis=0)
    bad = np.flatnonzero((p > 0) & (total <= p))
    if bad.size == 0:
        return
    reasons = []
    for i in bad[:MAX_LISTED].tolist():
        label = pts.label(i)
        if n_cover[i] == 0:
            reasons.append(f"{label} has production {p[i]:g} but no robot ever covers it")
        elif n_cover[i] == 1:
            r = int(np.flatnonzero(covered[:, i])[0])
            reasons.append(
                f"{label} is covered only by robot {scenario.robots[r].name!r}, whose "
                f"consumption {consumption[r, i]:g} is not above its production {p[i]:g}"
            )
        else:
            names = ", ".join(repr(scenario.robots[r].name) for r in np.flatnonzero(covered[:, i]))
            reasons.append(
                f"{label} is covered by robots {names}, whose total consumption {total[i]:g} is "
                f"not above its production {p[i]:g}"
            )
    more = f"; and {bad.size - MAX_LISTED} more" if bad.size > MAX_LISTED else ""
    noun = "point" if bad.size == 1 else "points"
    msg = (
        f"no speed controller can keep the field bounded at {bad.size} {noun}: "
        + "; ".join(reasons)
        + more
        + " — move or add a path, enlarge a footprint, or raise the consumption there"
    )
    raise InfeasibleError(msg, points=tuple(bad.tolist()))
