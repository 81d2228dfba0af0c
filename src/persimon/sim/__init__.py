"""Exact event-driven and fixed-step simulation of the field, and its steady state."""

from persimon.sim._events import covered_intervals
from persimon.sim._files import load_simulation, write_simulation
from persimon.sim._fixed_step import simulate_fixed_step
from persimon.sim._result import SimulationResult
from persimon.sim._simulate import simulate, simulate_arrays
from persimon.sim._steady import SteadyState, multi_robot_peak_bound, steady_state_peak

__all__ = [
    "SimulationResult",
    "SteadyState",
    "covered_intervals",
    "load_simulation",
    "multi_robot_peak_bound",
    "simulate",
    "simulate_arrays",
    "simulate_fixed_step",
    "steady_state_peak",
    "write_simulation",
]
