"""persimon.geometry."""
