"""The cyclic collector around the CLI's imports (imports nothing heavy: main() pauses the
collector through it before typer and numpy are imported)."""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

__all__ = ["importing", "pause_gc_until_command", "resume_gc"]

# Imports allocate some 10^5 long-lived objects (functions, classes, dicts); the cyclic
# collector's passes over them free nothing and cost ~30 ms over a solve's imports
# (docs/performance.md). In a `persimon` process (main()), the collector is paused while the
# CLI imports and builds a command and while a command imports, and what was allocated
# meanwhile is frozen (gc.freeze(): never traversed again; pausing alone would only postpone
# the passes) before it runs again, as usual, during the command's work. Elsewhere (the app
# called in-process, as the tests do) nothing is frozen: the process goes on after the command.
_in_main = [False]
_paused = [False]


@contextlib.contextmanager
def importing() -> Iterator[None]:
    """Import heavy modules inside this block: no collector passes over what they allocate."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if _in_main[0]:
            gc.freeze()
        if was:
            gc.enable()


def pause_gc_until_command() -> None:
    """Pause the collector until a command's body starts; called by :func:`main` only."""
    _in_main[0] = True
    if gc.isenabled():
        gc.disable()
        _paused[0] = True


def resume_gc() -> None:
    """Undo :func:`pause_gc_until_command` (a no-op when it did not pause)."""
    if _paused[0]:
        _paused[0] = False
        gc.freeze()
        gc.enable()
