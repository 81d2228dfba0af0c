"""Modules imported when first used: ``scipy.sparse`` stays out of a solve that needs none of it.

``import scipy.sparse`` costs about 0.1 s (docs/performance.md). The default solve builds its
LPs with :mod:`persimon._sparse`; the modules of the other objectives, stages and the
simulator's LP still use scipy.sparse, and are imported with the controllers. They name it
through :data:`scipy_sparse`, which imports it at the first attribute looked up (a function
call, never at import); type checkers see the real module::

    if TYPE_CHECKING:
        import scipy.sparse as sps
    else:
        from persimon._lazy import scipy_sparse as sps
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any

__all__ = ["LazyModule", "lazy_exports", "scipy_sparse"]


class LazyModule:
    """Stands for the module ``name`` and imports it at the first attribute looked up.

    Examples
    --------
    >>> json = LazyModule("json")
    >>> json.dumps([1])
    '[1]'
    """

    def __init__(self, name: str) -> None:
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attr: str) -> Any:
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attr)

    def __repr__(self) -> str:
        return f"<lazy module {self._name!r}>"


scipy_sparse = LazyModule("scipy.sparse")


def lazy_exports(package: str, sources: dict[str, str]) -> Callable[[str], Any]:
    """A package's module ``__getattr__`` that imports ``sources[name]`` at first use.

    ``sources`` maps each exported name to the module that defines it; the first lookup
    imports that module and keeps the value in the package (later lookups are plain). Any
    other name raises the usual ``AttributeError``. Used where a package's import must stay
    light (``import persimon`` before a command's ``main()`` pauses the collector; a margin
    solve that never runs the variance objective or a trajectory).

    Examples
    --------
    >>> get = lazy_exports("json", {"JSONDecodeError": "json.decoder"})
    >>> get("JSONDecodeError").__name__
    'JSONDecodeError'
    """

    def lookup(name: str) -> Any:
        if name not in sources:
            msg = f"module {package!r} has no attribute {name!r}"
            raise AttributeError(msg)
        value = getattr(importlib.import_module(sources[name]), name)
        setattr(sys.modules[package], name, value)
        return value

    return lookup
