"""persimon: optimal speed controllers for persistent robotic tasks.

Robots travel fixed closed paths; persimon chooses their speeds so that a field that grows
everywhere (dust, uncertainty) and shrinks under the robots' footprints stays bounded, with the
largest margin or the lowest peak. See ``docs/theory.md`` for the mathematics.
"""

from persimon.errors import (
    DeadlockError,
    InfeasibleError,
    InputError,
    PersimonError,
    RuntimeFault,
    ScenarioError,
    SolutionFileError,
    SolverError,
)
from persimon.motion import SpeedProfile

__version__ = "0.1.0"

__all__ = [
    "DeadlockError",
    "InfeasibleError",
    "InputError",
    "PersimonError",
    "RuntimeFault",
    "ScenarioError",
    "SolutionFileError",
    "SolverError",
    "SpeedProfile",
    "__version__",
]
