"""Stage lines on stderr for long commands: loading, coverage, solving, each with its time."""

from __future__ import annotations

import sys
import time
from typing import Any

__all__ = ["Stages"]


class Stages:
    """``stage(name)`` starts a stage; ``stage.done()`` ends the last one.

    ``enabled`` None: on when stderr is a terminal (never in pipes, files or tests). Lines go
    to stderr through rich, so stdout (tables, JSON) is untouched; there is no live display to
    tear down, so an error in the middle of a stage leaves the terminal clean.
    """

    def __init__(self, enabled: bool | None) -> None:
        self.show = sys.stderr.isatty() if enabled is None else bool(enabled)
        self._console: Any = None
        self._current: tuple[str, float] | None = None

    def __call__(self, name: str) -> None:
        self.done()
        if not self.show:
            return
        if self._console is None:
            from rich.console import Console

            self._console = Console(stderr=True, highlight=False)
        self._console.print(f"[dim]{name} …[/dim]")
        self._current = (name, time.perf_counter())

    def done(self) -> None:
        if self._current is not None:
            name, t0 = self._current
            self._console.print(f"[dim]{name}: {time.perf_counter() - t0:.2f} s[/dim]")
            self._current = None
