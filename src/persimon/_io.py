"""Small file helpers shared by every command: atomic writes, strict JSON."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from persimon.errors import InputError

__all__ = ["atomic_write", "check_writable", "to_jsonable", "write_json"]


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and tuples to plain JSON types; NaN/inf become ``None``."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def atomic_write(
    path: str | os.PathLike[str], write: Callable[[Path], object], *, what: str = "file"
) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it into place.

    Nothing appears at ``path`` unless ``write`` returns normally, so a failed command never
    leaves a half-written output behind. An ``OSError`` while creating or writing the file
    becomes an :class:`~persimon.errors.InputError` ``cannot write the <what> <path>: ...``.
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix,
                                        dir=target.parent)
    except OSError as e:
        raise _write_error(target, what, e) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        # mkstemp creates 0600; outputs are ordinary files, so apply the usual umask instead.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException as e:
        tmp.unlink(missing_ok=True)
        if isinstance(e, OSError):
            raise _write_error(target, what, e) from None
        raise
    return target


def check_writable(directory: str | os.PathLike[str], what: str = "folder") -> Path:
    """Create ``directory`` if needed and check that files can be made in it.

    A command with several outputs calls this for every output folder before writing the
    first file, so an unwritable second output does not leave the first one behind.
    Raises :class:`~persimon.errors.InputError` (``cannot write the <what> <directory>``).
    """
    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
        # Creating a file is the only reliable test (permissions, read-only mounts, root).
        with tempfile.TemporaryFile(dir=d):
            pass
    except OSError as e:
        raise _write_error(d, what, e) from None
    return d


def _write_error(target: Path, what: str, e: OSError) -> InputError:
    # An unwritable output (missing parent that cannot be made, no permission, a directory in
    # the way, a full disk) is the user's to fix: one clean message, not a traceback.
    return InputError(
        f"cannot write the {what} {target}: {e.strerror or e}; choose a writable location"
    )


def write_json(
    path: str | os.PathLike[str], obj: Any, *, indent: int | None = 1, what: str = "file"
) -> Path:
    """Write ``obj`` as strict JSON (no NaN) atomically (errors as in :func:`atomic_write`)."""
    text = json.dumps(to_jsonable(obj), indent=indent, allow_nan=False)
    return atomic_write(path, lambda p: p.write_text(text + "\n", encoding="utf-8"), what=what)
