"""persimon.scenario."""
