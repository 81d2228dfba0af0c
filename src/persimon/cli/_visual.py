"""persimon visual command(s): registered on the shared typer app."""
