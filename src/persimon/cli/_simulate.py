"""persimon simulate command(s): registered on the shared typer app."""
