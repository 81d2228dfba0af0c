"""persimon.runtime."""
