"""Exact event-driven and fixed-step simulation of the field, and its steady state."""

from persimon.sim._adaptive import Observations, ProductionEstimator, observe_linear
from persimon.sim._adaptive_run import simulate_adaptive
from persimon.sim._events import covered_intervals
from persimon.sim._files import load_simulation, write_simulation
from persimon.sim._fixed_step import simulate_fixed_step
from persimon.sim._kalman import (
    kalman_lap_peaks,
    kalman_periodic_state,
    riccati_step,
    simulate_kalman_arrays,
)
from persimon.sim._result import SimulationResult
from persimon.sim._simulate import simulate, simulate_arrays
from persimon.sim._steady import SteadyState, multi_robot_peak_bound, steady_state_peak

__all__ = [
    "Observations",
    "ProductionEstimator",
    "SimulationResult",
    "SteadyState",
    "covered_intervals",
    "kalman_lap_peaks",
    "kalman_periodic_state",
    "load_simulation",
    "multi_robot_peak_bound",
    "observe_linear",
    "riccati_step",
    "simulate",
    "simulate_adaptive",
    "simulate_arrays",
    "simulate_fixed_step",
    "simulate_kalman_arrays",
    "steady_state_peak",
    "write_simulation",
]
