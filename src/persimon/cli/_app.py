"""The typer application and the error boundary shared by every command."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import typer

from persimon.cli._gc import resume_gc
from persimon.errors import PersimonError, exit_code_for

__all__ = ["app", "app_for", "check_suffix", "command", "flow_help"]

_SETTINGS: dict[str, Any] = {
    "name": "persimon",
    "help": (
        "Optimal speed controllers for persistent robotic tasks: robots on fixed closed paths "
        "that sweep or monitor a changing environment forever.\n\n"
        "Exit status: 0 success, 2 invalid input, 3 no controller can do it, 4 solver failure, "
        "5 deadlock detected, 6 runtime failure."
    ),
    "no_args_is_help": True,
    "add_completion": False,
    "pretty_exceptions_enable": False,
}

app = typer.Typer(**_SETTINGS)


def _no_options() -> None:
    """The group of :func:`app_for`'s one command takes no options of its own."""


def app_for(argv: list[str]) -> typer.Typer:
    """The app that runs ``argv``: a group holding only the named command, else :data:`app`.

    typer turns every registered command's signature into click parameters before it looks
    at the arguments (about 30 ms for the 16 commands); a group of the one command named
    first on the command line parses, helps and fails the same way (its command path is
    still ``persimon NAME``), so only that command pays. Anything else (no arguments, an
    option first, an unknown name) gets the full application, its help and its suggestions.
    """
    chosen = [c for c in app.registered_commands if argv and c.name == argv[0]]
    if len(chosen) != 1:
        return app
    one = typer.Typer(**_SETTINGS, callback=_no_options)
    one.registered_commands = chosen
    return one

F = TypeVar("F", bound=Callable[..., Any])

def check_suffix(path: Any, suffixes: tuple[str, ...], option: str = "--output") -> None:
    """Refuse an output name whose suffix does not say what is written (before any work).

    A JSON document written to ``result.txt`` or ``sol.yaml`` would be silently misnamed.
    """
    from pathlib import Path

    from persimon.errors import InputError

    p = Path(path)
    if p.suffix.lower() not in suffixes:
        msg = (
            f"{option} {p}: the file name must end in {' or '.join(suffixes)} "
            f"(got {p.suffix or 'no suffix'!r})"
        )
        raise InputError(msg)


def flow_help(doc: str) -> str:
    r"""A docstring as help text: each paragraph on one line, so the help reflows evenly.

    typer (rich mode) rewraps only the first paragraph and keeps the docstring's own line
    breaks in the others, which leaves them ragged at any terminal width.

    Examples
    --------
    >>> flow_help("One\n    two.\n\n    Three\n    four.")
    'One two.\n\nThree four.'
    """
    import inspect

    paragraphs = inspect.cleandoc(doc).split("\n\n")
    return "\n\n".join(" ".join(p.split()) for p in paragraphs if p.strip())


def command(*args: Any, **kwargs: Any) -> Callable[[F], F]:
    """Register a CLI command whose persimon errors become one stderr line and an exit code.

    The wrapped function is the thin shell: parse options, call the library, write outputs.
    Any :class:`~persimon.errors.PersimonError` is printed as ``persimon: error: <message>``
    (a single line, no traceback) and mapped to its exit status.
    """

    def decorate(fn: F) -> F:
        if "help" not in kwargs and fn.__doc__:
            kwargs["help"] = flow_help(fn.__doc__)

        @functools.wraps(fn)
        def wrapper(*a: Any, **kw: Any) -> Any:
            resume_gc()  # the command's work runs with the collector on
            try:
                return fn(*a, **kw)
            except PersimonError as e:
                line = " ".join(str(e).split())
                print(f"persimon: error: {line}", file=sys.stderr)
                raise typer.Exit(exit_code_for(e)) from None
            except MemoryError:
                # The options that decide allocations are checked before allocating
                # (docs/limits.md); what is left is an input too large for this machine.
                print(
                    f"persimon: error: {fn.__name__.removesuffix('_command')}: out of memory; "
                    "the inputs are too large for this machine (docs/limits.md)",
                    file=sys.stderr,
                )
                raise typer.Exit(2) from None

        app.command(*args, **kwargs)(wrapper)
        return fn

    return decorate
