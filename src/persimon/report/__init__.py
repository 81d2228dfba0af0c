"""persimon.report."""
