"""Parameter sweeps: many solve + simulate runs, on one machine or a Dask cluster.

:func:`load_sweep` reads a sweep file (a base scenario and a grid or seeded sample over
:data:`PARAMETERS`), :func:`run_sweep` runs it through joblib (loky, or Dask with the extra
``persimon[dask]``) into a resumable CSV table. Format and columns: ``docs/sweep.md``.
"""

from persimon.sweep._parameters import PARAMETERS, Parameter
from persimon.sweep._point import run_point
from persimon.sweep._run import SweepReport, read_rows, run_sweep
from persimon.sweep._spec import SweepPoint, SweepSpec, load_sweep, sweep_from_dict

__all__ = [
    "PARAMETERS",
    "Parameter",
    "SweepPoint",
    "SweepReport",
    "SweepSpec",
    "load_sweep",
    "read_rows",
    "run_point",
    "run_sweep",
    "sweep_from_dict",
]
