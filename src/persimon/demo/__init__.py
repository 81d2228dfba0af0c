"""persimon.demo."""
