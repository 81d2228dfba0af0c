"""persimon.plotting."""
