"""An independent oracle for the margin LP with waiting (theory §5): a dense-ish, scipy-built
formulation on rectangular cells, solved by ``scipy.optimize.linprog`` — separate code from the
sparse highspy builder of :mod:`persimon.controllers` that it checks."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import scipy.sparse as sps
from scipy.optimize import linprog

from persimon.avoidance import margin_with_waiting
from persimon.errors import SolverError
from persimon.motion import SpeedProfile


def _counted(scenario: Any) -> np.ndarray:
    p = np.asarray(scenario.points.production, dtype=np.float64)
    covered = np.zeros(p.size, dtype=bool)
    for r, arcs in zip(scenario.robots, scenario.coverage(), strict=True):
        covered |= (arcs.counts() > 0) & (np.asarray(r.consumption) > 0)
    return covered


def oracle_margin_with_waiting(
    scenario: Any, waiting: Mapping[str, float], *, count: int | None = None,
) -> tuple[float, dict[str, SpeedProfile]]:
    """The margin LP of theory §4.1 with ``Δ_r`` added to each period (module docstring).

    Rectangular cells: ``count`` equal cells per robot (default its basis ``count``, else
    40). Solved with HiGHS through :func:`scipy.optimize.linprog`; the margin is recomputed
    from the returned speeds before it is returned.

    Returns
    -------
    margin : float
        ``min_q Σ c τ/(T + Δ) − p`` of the returned controllers (field units/s).
    profiles : dict of str to SpeedProfile
    """
    robots = scenario.robots
    mask = _counted(scenario)
    idx = np.flatnonzero(mask)
    p = np.asarray(scenario.points.production, dtype=np.float64)[idx]
    blocks, lam, lo_b, hi_b, bps = [], [], [], [], []
    for r, arcs in zip(robots, scenario.coverage(), strict=True):
        J = int(count or getattr(r.basis, "count", None) or 40)
        b = np.linspace(0.0, r.path.length, J + 1)
        vmin, vmax = r.speed.cell_bounds(b)
        phi = sps.csr_array(arcs.cell_overlap(b))[idx]
        blocks.append(sps.csr_array(phi.multiply(np.asarray(r.consumption)[idx][:, None])))
        lam.append(np.diff(b))
        lo_b.append(1.0 / np.asarray(vmax, dtype=np.float64))
        hi_b.append(1.0 / np.asarray(vmin, dtype=np.float64))
        bps.append(b)
    sizes = [lam_r.size + 1 for lam_r in lam]  # y_r (J_r) then t_r
    offs = np.concatenate(([0], np.cumsum(sizes)))
    n_var = int(offs[-1]) + 1  # + B
    # Point rows: -Σ c Φ y + B <= -p.
    cols = []
    for blk in blocks:
        cols.append(-blk)
        cols.append(sps.csr_array((idx.size, 1)))
    A_pts = sps.hstack([*cols, sps.csr_array(np.ones((idx.size, 1)))], format="csr")
    rows_ub = [A_pts]
    b_ub = [-p]
    A_eq = sps.lil_array((len(robots), n_var))
    for k, r in enumerate(robots):
        J = lam[k].size
        o = int(offs[k])
        A_eq[k, o:o + J] = lam[k]
        A_eq[k, o + J] = float(waiting.get(r.name, 0.0))
        # y - t/vmin <= 0 and t/vmax - y <= 0
        box = sps.lil_array((2 * J, n_var))
        for j in range(J):
            box[j, o + j] = 1.0
            box[j, o + J] = -hi_b[k][j]
            box[J + j, o + j] = -1.0
            box[J + j, o + J] = lo_b[k][j]
        rows_ub.append(sps.csr_array(box))
        b_ub.append(np.zeros(2 * J))
    c = np.zeros(n_var)
    c[-1] = -1.0
    bounds = [(0, None)] * (n_var - 1) + [(None, None)]
    res = linprog(c, A_ub=sps.vstack(rows_ub, format="csr"), b_ub=np.concatenate(b_ub),
                  A_eq=sps.csr_array(A_eq), b_eq=np.ones(len(robots)), bounds=bounds,
                  method="highs")
    if res.status != 0 or res.x is None:
        msg = f"the margin LP with waiting failed: {res.message} (HiGHS status {res.status})"
        raise SolverError(msg)
    profiles = {}
    for k, r in enumerate(robots):
        J = lam[k].size
        o = int(offs[k])
        t = float(res.x[o + J])
        alpha = np.clip(res.x[o:o + J] / t, lo_b[k], hi_b[k])
        profiles[r.name] = SpeedProfile(bps[k], 1.0 / alpha)
    margin = margin_with_waiting(scenario, profiles, waiting)
    if abs(margin - (-res.fun)) > 1e-6 * max(1.0, abs(margin)):
        msg = (f"the margin LP with waiting reported {-res.fun:.9g} but the returned speeds "
               f"give {margin:.9g}; refusing an unverified result")
        raise SolverError(msg)
    return margin, profiles
