"""persimon.avoidance."""
