"""persimon runtime command(s): registered on the shared typer app."""
