"""persimon: optimal speed controllers for persistent robotic tasks.

Robots travel fixed closed paths; persimon chooses their speeds so that a field that grows
everywhere (dust, uncertainty) and shrinks under the robots' footprints stays bounded, with the
largest margin or the lowest peak. See ``docs/theory.md`` for the mathematics.
"""

from typing import TYPE_CHECKING as _TYPE_CHECKING

from persimon._lazy import lazy_exports as _lazy_exports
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

if _TYPE_CHECKING:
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


# SpeedProfile on first use: `import persimon` (every `persimon` command, before its main()
# can pause the collector) does not import numpy (docs/performance.md).
__getattr__ = _lazy_exports(__name__, {"SpeedProfile": "persimon.motion"})
