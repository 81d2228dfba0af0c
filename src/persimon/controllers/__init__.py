"""persimon.controllers."""
