"""persimon zones command(s): registered on the shared typer app."""
