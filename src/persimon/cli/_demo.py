"""persimon demo command(s): registered on the shared typer app."""
