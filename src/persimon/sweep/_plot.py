"""One figure of a sweep table: a column against another, optionally grouped."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from persimon.errors import InputError

__all__ = ["plot_sweep"]


def plot_sweep(rows: Sequence[dict[str, str]], x: str, y: str, *, group: str | None = None,
               ax: Any = None) -> Any:
    """Plot column ``y`` against ``x`` (rows with an empty ``y`` are left out); returns the
    lines, one per value of ``group``. matplotlib is imported only here."""
    if not rows:
        msg = "the sweep table has no rows"
        raise InputError(msg)
    for name, what in ((x, "--x"), (y, "--y"), (group, "--group")):
        if name is not None and name not in rows[0]:
            msg = f"{what} {name!r} is not a column (columns: {', '.join(rows[0])})"
            raise InputError(msg)
    if ax is None:
        import matplotlib.pyplot as plt

        ax = plt.gca()
    groups: dict[str, list[tuple[float, float]]] = {}
    for r in rows:
        if r[y] == "":
            continue
        try:
            pt = (float(r[x]), float(r[y]))
        except ValueError as e:
            msg = f"columns {x!r} and {y!r} must be numbers (got {r[x]!r}, {r[y]!r})"
            raise InputError(msg) from e
        groups.setdefault("" if group is None else f"{group} = {r[group]}", []).append(pt)
    lines = []
    for label, pts in sorted(groups.items()):
        a = np.array(sorted(pts))
        (line,) = ax.plot(a[:, 0], a[:, 1], "o-", label=label or None)
        lines.append(line)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    if group is not None:
        ax.legend()
    return lines
