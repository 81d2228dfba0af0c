"""persimon.sim."""
