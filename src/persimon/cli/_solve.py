"""persimon solve command(s): registered on the shared typer app."""
