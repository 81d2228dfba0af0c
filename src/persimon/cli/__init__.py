"""Command-line interface: a thin shell over the library (``persimon --help``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import typer

__all__ = ["COMMANDS", "app", "entry", "main"]

#: The module that registers each command (tests/cli/test_startup.py checks it against the
#: registered commands): a `persimon NAME ...` process imports only NAME's module.
COMMANDS = {
    "coverage": "_coverage",
    "solve": "_solve",
    "simulate": "_simulate",
    "zones": "_zones",
    "plot": "_visual",
    "animate": "_visual",
    "report": "_visual",
    "demo": "_demo",
    "agent": "_runtime",
    "run": "_runtime",
    "replay": "_runtime",
    "clear-zone": "_runtime",
    "sweep": "_sweep",
    "plot-sweep": "_sweep",
    "check": "_check",
    "plan-paths": "_plan_paths",
}
#: Each command lives in its own module and registers itself on ``app`` when imported (in
#: this order: the order of ``persimon --help``).
_COMMAND_MODULES = tuple(dict.fromkeys(COMMANDS.values()))


def _load_app(command: str | None = None) -> typer.Typer:
    """The typer application with every command registered (imports typer and the commands).

    ``command``: a command name of :data:`COMMANDS`: only its module is imported (the others
    cost ~7 ms of a start); the app then holds that module's commands (and any imported
    before), which is all :func:`persimon.cli._app.app_for` needs to run it.
    """
    import importlib

    from persimon.cli._app import app

    names = (COMMANDS[command],) if command in COMMANDS else _COMMAND_MODULES
    for name in names:
        importlib.import_module(f"persimon.cli.{name}")
    return app


def __getattr__(name: str) -> Any:
    # `app` on first use: the console script imports this package for main(), which pauses
    # the cyclic collector before the imports (typer, numpy, the commands) happen.
    if name == "app":
        return _load_app()
    msg = f"module 'persimon.cli' has no attribute {name!r}"
    raise AttributeError(msg)


def main() -> None:
    """Entry point of the ``persimon`` console script.

    Usage errors found while parsing (a missing or unknown option, a value of the wrong type)
    are printed like every other error: one line ``persimon: error: ...`` on stderr, exit 2,
    instead of typer's multi-line box. It ends with ``sys.exit`` after ``gc.freeze()`` (see
    the end): a caller that catches the ``SystemExit`` keeps a frozen collector.
    """
    import sys

    from persimon.cli._gc import pause_gc_until_command, resume_gc

    # The collector is paused from here until a command's body starts: the imports (typer,
    # numpy, the command modules) and typer building the command's parameters allocate
    # some 10^5 long-lived objects that its passes would traverse for nothing (8 ms over the
    # imports alone before main() paused them; docs/performance.md).
    pause_gc_until_command()
    # numpy's OpenBLAS starts a thread pool at import (one thread per core) whose threads
    # spin between calls: the CLI's work is sparse products, vector operations and HiGHS
    # (single-threaded), so the pool only burns CPU (0.1 s of a 0.5 s `persimon solve` on
    # 2 cores, docs/performance.md). One thread unless the user chose otherwise; child
    # processes (agents, sweep workers) inherit it, which also avoids oversubscription.
    import os

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    app = _load_app(sys.argv[1] if len(sys.argv) > 1 else None)
    # typer ships its own copy of click (typer._click, typer >= 0.29 as pinned in
    # pyproject.toml); its exceptions are what the parser raises.
    from typer._click.exceptions import ClickException, NoArgsIsHelpError

    from persimon.cli._app import app_for

    run = app_for(sys.argv[1:])
    try:
        code = run(standalone_mode=False)
    except NoArgsIsHelpError:
        app()  # no arguments at all (every command loaded): the usual help screen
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


def entry() -> None:
    """The ``persimon`` console script and ``python -m persimon``: :func:`main`, then the exit.

    When :func:`main` has returned, the command has written and closed its outputs, and the
    interpreter's own exit would deallocate every module's objects one by one (~7 ms after a
    solve, docs/performance.md) in a process that is about to end. Instead this runs the
    ``atexit`` handlers (logging's flush, thread-pool joins, ``weakref.finalize`` callbacks),
    flushes stdout and stderr, and ends the process with that status (``os._exit``), as the
    exit would have. It keeps the ordinary exit whenever that could do more: another thread
    is alive (the exit would join it), or a flush fails (a closed pipe: Python's own report).
    In-process callers (the tests) use :func:`main`, which ends with ``sys.exit``.
    """
    import atexit
    import os
    import sys
    import threading

    try:
        main()
        code: int | str | None = 0
    except SystemExit as e:
        code = e.code
    run_exitfuncs = getattr(atexit, "_run_exitfuncs", None)
    if run_exitfuncs is None or threading.active_count() > 1:
        sys.exit(code)
    if code is None:
        status = 0
    elif isinstance(code, int):
        status = code
    else:  # sys.exit("message"): printed to stderr, status 1
        print(code, file=sys.stderr)
        status = 1
    run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        sys.exit(status)
    os._exit(status)
