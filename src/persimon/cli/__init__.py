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
)
for _name in _COMMAND_MODULES:
    importlib.import_module(f"persimon.cli.{_name}")


def main() -> None:
    """Entry point of the ``persimon`` console script."""
    app()
