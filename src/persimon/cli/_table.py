"""Tables and lines on stdout: rich on a terminal, plain text (without importing rich) elsewhere.

On a terminal, rich draws the table (bold header, wrapped to the terminal's width) and prints
the lines. When stdout is a pipe or a file (scripts, CI, benchmarks), the same table is drawn
here in the same box characters, one row per line and never shrunk to 80 columns, and lines are
printed as they are: no import of rich (~19 ms of a `persimon solve`, docs/performance.md) and
no markup interpretation of text such as ``robots[1]``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

__all__ = ["Out", "plain_table"]


def plain_table(title: str | None, columns: Sequence[tuple[str, str]],
                rows: Sequence[Sequence[str]]) -> str:
    """The table as rich's default box (heavy head) draws it, without colour or wrapping.

    ``columns``: ``(header, justify)`` with justify ``"left"`` or ``"right"``. The title is
    centred over the table when it is narrower, else printed as it is.

    Examples
    --------
    >>> print(plain_table("t", [("a", "left"), ("b", "right")], [["x", "1.5"]]))
         t
    ┏━━━┳━━━━━┓
    ┃ a ┃   b ┃
    ┡━━━╇━━━━━┩
    │ x │ 1.5 │
    └───┴─────┘
    """
    widths = [max([len(h), *(len(r[k]) for r in rows)]) for k, (h, _) in enumerate(columns)]

    def cells(values: Sequence[str], left: str, sep: str, right: str) -> str:
        parts = [
            f" {v.rjust(w) if j == 'right' else v.ljust(w)} "
            for v, w, (_, j) in zip(values, widths, columns, strict=True)
        ]
        return left + sep.join(parts) + right

    def rule(left: str, fill: str, sep: str, right: str) -> str:
        return left + sep.join(fill * (w + 2) for w in widths) + right

    lines = [
        rule("┏", "━", "┳", "┓"),
        cells([h for h, _ in columns], "┃", "┃", "┃"),
        rule("┡", "━", "╇", "┩"),
        *(cells(r, "│", "│", "│") for r in rows),
        rule("└", "─", "┴", "┘"),
    ]
    if title:
        width = len(lines[0])
        lines.insert(0, " " * ((width - len(title)) // 2) + title if len(title) < width else title)
    return "\n".join(lines)


class Out:
    """Where a command prints its summary: :meth:`table` and :meth:`line`."""

    def __init__(self) -> None:
        self.terminal = sys.stdout.isatty()
        self._console: Any = None

    def _rich(self) -> Any:
        if self._console is None:
            from rich.console import Console

            self._console = Console()
        return self._console

    def table(self, title: str | None, columns: Sequence[tuple[str, str]],
              rows: Sequence[Sequence[str]]) -> None:
        """A table of strings; ``columns`` as in :func:`plain_table`."""
        if not self.terminal:
            print(plain_table(title, columns, rows))
            return
        from rich.table import Table

        table = Table(title=title)
        for header, justify in columns:
            table.add_column(header, justify=justify)  # type: ignore[arg-type]
        for r in rows:
            table.add_row(*r)
        self._rich().print(table)

    def line(self, text: str) -> None:
        """One line of text (rich's wrapping and highlighting on a terminal)."""
        if self.terminal:
            self._rich().print(text)
        else:
            print(text)
