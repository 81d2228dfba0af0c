"""Command-line interface: a thin shell over the library (``persimon --help``)."""

from __future__ import annotations

import importlib

from persimon.cli._app import app

__all__ = ["app", "main"]

# Each command lives in its own module and registers itself on ``app`` when imported.
_COMMAND_MODULES = (
    "_coverage",
    "_solve",
    "_simulate",
    "_zones",
    "_visual",
    "_demo",
    "_runtime",
    "_sweep",
    "_check",
    "_plan_paths",
)
for _name in _COMMAND_MODULES:
    importlib.import_module(f"persimon.cli.{_name}")


def main() -> None:
    """Entry point of the ``persimon`` console script.

    Usage errors found while parsing (a missing or unknown option, a value of the wrong type)
    are printed like every other error: one line ``persimon: error: ...`` on stderr, exit 2,
    instead of typer's multi-line box. It ends with ``sys.exit`` after ``gc.freeze()`` (see
    the end): a caller that catches the ``SystemExit`` keeps a frozen collector.
    """
    import sys

    # typer ships its own copy of click (typer._click, typer >= 0.29 as pinned in
    # pyproject.toml); its exceptions are what the parser raises.
    from typer._click.exceptions import ClickException, NoArgsIsHelpError

    from persimon.cli._app import app_for, pause_gc_until_command, resume_gc

    pause_gc_until_command()  # typer builds the command's parameters (and imports pydantic)
    run = app_for(sys.argv[1:])
    try:
        code = run(standalone_mode=False)
    except NoArgsIsHelpError:
        app()  # no arguments at all: the usual help screen
        return
    except ClickException as e:
        resume_gc()
        ctx = getattr(e, "ctx", None)
        where = f" (see {ctx.command_path} --help)" if ctx is not None else ""
        line = " ".join(e.format_message().split())
        print(f"persimon: error: {line}{where}", file=sys.stderr)
        sys.exit(e.exit_code)
    # The command is done and has closed its outputs. gc.freeze() moves what it allocated out
    # of the collector's reach, so the interpreter's exit skips the full collection of it all
    # (75 ms after a 10,000-point solve, docs/performance.md). The cost: finalizers of objects
    # in reference cycles do not run at exit; no output relies on one (each command closes
    # its files, transports and processes itself), and stdout/stderr are flushed at exit.
    import gc

    gc.freeze()
    sys.exit(code if isinstance(code, int) else 0)
