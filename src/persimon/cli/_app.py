"""The typer application and the error boundary shared by every command."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import typer

from persimon.errors import PersimonError, exit_code_for

__all__ = ["app", "command"]

app = typer.Typer(
    name="persimon",
    help=(
        "Optimal speed controllers for persistent robotic tasks: robots on fixed closed paths "
        "that sweep or monitor a changing environment forever.\n\n"
        "Exit status: 0 success, 2 invalid input, 3 no controller can do it, 4 solver failure, "
        "5 deadlock detected, 6 runtime failure."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

F = TypeVar("F", bound=Callable[..., Any])


def command(*args: Any, **kwargs: Any) -> Callable[[F], F]:
    """Register a CLI command whose persimon errors become one stderr line and an exit code.

    The wrapped function is the thin shell: parse options, call the library, write outputs.
    Any :class:`~persimon.errors.PersimonError` is printed as ``persimon: error: <message>``
    (a single line, no traceback) and mapped to its exit status.
    """

    def decorate(fn: F) -> F:
        @functools.wraps(fn)
        def wrapper(*a: Any, **kw: Any) -> Any:
            try:
                return fn(*a, **kw)
            except PersimonError as e:
                line = " ".join(str(e).split())
                print(f"persimon: error: {line}", file=sys.stderr)
                raise typer.Exit(exit_code_for(e)) from None

        app.command(*args, **kwargs)(wrapper)
        return fn

    return decorate
