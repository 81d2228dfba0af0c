"""persimon coverage command(s): registered on the shared typer app."""
