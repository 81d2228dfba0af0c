"""Exact event-driven and fixed-step simulation of the field, and its steady state."""

from persimon.sim._fixed_step import simulate_fixed_step
from persimon.sim._result import SimulationResult
from persimon.sim._simulate import simulate, simulate_arrays

__all__ = ["SimulationResult", "simulate", "simulate_arrays", "simulate_fixed_step"]
