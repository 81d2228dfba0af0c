"""The one exception tree of persimon.

Every error persimon raises on purpose derives from :class:`PersimonError` and also from
the builtin a caller would naturally catch::

    PersimonError (Exception)
    ├── InputError (ValueError)                 exit 2: the input is wrong
    │   ├── ScenarioError                       a scenario file or model is invalid
    │   └── SolutionFileError                   a solution / simulation / log file is invalid
    ├── InfeasibleError (ValueError)            exit 3: no controller can do it
    ├── SolverError (RuntimeError)              exit 4: the LP solver failed, or its answer
    │                                            did not survive independent verification
    ├── DeadlockError (RuntimeError)            exit 5: a cycle of waiting robots was detected
    └── RuntimeFault (RuntimeError)             exit 6: the distributed runtime failed

The command-line interface maps each class to one line on stderr and the exit status in
:data:`EXIT_CODES`; library callers get the exception (or, for solvers, a status on the
result: an exception only where the caller cannot go on).

Messages follow one shape: *what* is wrong, *where* (a field path such as
``robots[1].speed.min`` or a point as ``points[i] (x, y)``), what was *expected*, what came,
and, where it helps, what to do.
"""

from __future__ import annotations

__all__ = [  # noqa: RUF022 - plain sorted() order, pinned by tests/test_exported_members.py
    "DeadlockError",
    "EXIT_CODES",
    "InfeasibleError",
    "InputError",
    "PersimonError",
    "RuntimeFault",
    "ScenarioError",
    "SolutionFileError",
    "SolverError",
    "exit_code_for",
]


class PersimonError(Exception):
    """Base class of every error persimon raises on purpose."""


class InputError(PersimonError, ValueError):
    """An input (file, option, argument) is invalid. CLI exit status 2."""


class ScenarioError(InputError):
    """A scenario file or scenario model is invalid."""


class SolutionFileError(InputError):
    """A solution, simulation or log file is invalid or does not match the scenario."""


class InfeasibleError(PersimonError, ValueError):
    """No speed controller within the limits can keep the field bounded. CLI exit status 3.

    Parameters
    ----------
    message : str
        One-line explanation naming the points and the limit that binds.
    points : sequence of int, optional
        Zero-based indices (in the scenario file) of the points that cannot be stabilised.
    """

    def __init__(self, message: str, points: tuple[int, ...] = ()) -> None:
        super().__init__(message)
        self.points = tuple(int(i) for i in points)


class SolverError(PersimonError, RuntimeError):
    """The LP solver failed or returned a result that did not verify. CLI exit status 4."""


class DeadlockError(PersimonError, RuntimeError):
    """A cycle of robots waiting for each other was detected. CLI exit status 5."""


class RuntimeFault(PersimonError, RuntimeError):  # noqa: N818 - a fault, not a bug report
    """The distributed runtime (agents, transport, monitor) failed. CLI exit status 6."""


#: CLI exit status per exception class; the most specific class wins.
EXIT_CODES: dict[type[PersimonError], int] = {
    InputError: 2,
    InfeasibleError: 3,
    SolverError: 4,
    DeadlockError: 5,
    RuntimeFault: 6,
}


def exit_code_for(error: BaseException) -> int:
    """Return the CLI exit status for ``error`` (1 for anything unforeseen).

    Examples
    --------
    >>> exit_code_for(ScenarioError("robots[0].speed.min must be > 0 m/s (got 0)"))
    2
    >>> exit_code_for(InfeasibleError("points[3] (1, 2) is never covered"))
    3
    """
    for cls in type(error).__mro__:
        if cls in EXIT_CODES:
            return EXIT_CODES[cls]
    return 1
