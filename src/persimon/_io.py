"""Small file helpers shared by every command: bounded reads, atomic writes, strict JSON.

Limits (see ``docs/limits.md``): an input file may hold at most :func:`max_input_bytes` bytes
(``PERSIMON_MAX_INPUT_BYTES``, default 128 MiB), and an option whose value decides an
allocation is refused when the estimate passes :func:`max_memory_bytes`
(``PERSIMON_MAX_MEMORY_BYTES``, default 1 GiB).
"""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from persimon.errors import InputError

__all__ = [
    "DEFAULT_MAX_INPUT_BYTES",
    "DEFAULT_MAX_MEMORY_BYTES",
    "atomic_write",
    "check_allocation",
    "check_input_file",
    "check_writable",
    "dumps_indented",
    "max_input_bytes",
    "max_memory_bytes",
    "read_input_bytes",
    "read_input_text",
    "to_jsonable",
    "write_json",
]

#: Default largest input file, in bytes (``PERSIMON_MAX_INPUT_BYTES`` raises it).
DEFAULT_MAX_INPUT_BYTES = 128 * 2**20
#: Default largest estimated allocation of one option, in bytes (``PERSIMON_MAX_MEMORY_BYTES``).
DEFAULT_MAX_MEMORY_BYTES = 2**30


def _limit_from_env(name: str, default: int) -> int:
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    try:
        value = int(float(text)) if text.lower() not in ("nan", "inf", "-inf") else -1
    except ValueError:
        value = -1
    if value <= 0:
        msg = f"environment variable {name} must be a number of bytes > 0 (got {text!r})"
        raise InputError(msg)
    return value


def max_input_bytes() -> int:
    """Largest input file accepted, in bytes: ``PERSIMON_MAX_INPUT_BYTES`` or 128 MiB."""
    return _limit_from_env("PERSIMON_MAX_INPUT_BYTES", DEFAULT_MAX_INPUT_BYTES)


def max_memory_bytes() -> int:
    """Largest estimated allocation of one option: ``PERSIMON_MAX_MEMORY_BYTES`` or 1 GiB."""
    return _limit_from_env("PERSIMON_MAX_MEMORY_BYTES", DEFAULT_MAX_MEMORY_BYTES)


def _size(n: float) -> str:
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def check_allocation(what: str, estimate: float, detail: str) -> None:
    """Refuse ``what`` (an option and its value) whose estimated allocation passes the limit.

    ``estimate`` is in bytes and ``detail`` says how it was counted (``"16 B per sample"``).
    Called before the allocation, so a runaway value fails at once instead of swapping.
    """
    limit = max_memory_bytes()
    if not math.isfinite(estimate) or estimate > limit:
        msg = (
            f"{what}: would allocate about {_size(estimate) if math.isfinite(estimate) else 'inf'}"
            f" ({detail}), more than the limit of {_size(limit)}; give a smaller value, or raise "
            "the limit with PERSIMON_MAX_MEMORY_BYTES (docs/limits.md)"
        )
        raise InputError(msg)


def check_input_file(path: str | os.PathLike[str], what: str) -> os.stat_result:
    """Check that ``path`` is a readable regular file within the input size limit.

    Folders, devices (``/dev/zero``), pipes and sockets are refused before anything opens them
    (opening a pipe would block; reading a device would not end). Raises
    :class:`~persimon.errors.InputError` ``<what> <path>: ...`` naming the option or file.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        kind = "a link to a missing file" if p.is_symlink() else "not found"
        # "scenario file not found: x" for a file, "--solution x: not found" for an option.
        msg = f"{what} {p}: {kind}" if what.startswith("-") else f"{what} {kind}: {p}"
        raise InputError(msg) from None
    except OSError as e:
        msg = f"{what} {p}: cannot read it ({e.strerror or e})"
        raise InputError(msg) from None
    if stat.S_ISDIR(st.st_mode):
        msg = f"{what} {p}: is a folder, expected a file"
        raise InputError(msg)
    if not stat.S_ISREG(st.st_mode):
        msg = f"{what} {p}: is not a regular file (a device, pipe or socket); give a file"
        raise InputError(msg)
    limit = max_input_bytes()
    if st.st_size > limit:
        msg = (
            f"{what} {p}: is {_size(st.st_size)}, more than the input limit of {_size(limit)}; "
            "raise it with PERSIMON_MAX_INPUT_BYTES (docs/limits.md)"
        )
        raise InputError(msg)
    if not os.access(p, os.R_OK):
        msg = f"{what} {p}: cannot read it (permission denied)"
        raise InputError(msg)
    return st


def read_input_bytes(path: str | os.PathLike[str], what: str) -> bytes:
    """Read an input file whole, refusing non-files and files over :func:`max_input_bytes`.

    The read itself is bounded (at most the limit plus one byte), so a file that grows, or a
    special file that :func:`check_input_file` could not see through, still stops at the limit.
    """
    check_input_file(path, what)
    limit = max_input_bytes()
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as e:
        msg = f"{what} {path}: cannot read it ({e.strerror or e})"
        raise InputError(msg) from None
    if len(data) > limit:
        msg = (
            f"{what} {path}: is more than the input limit of {_size(limit)}; raise it with "
            "PERSIMON_MAX_INPUT_BYTES (docs/limits.md)"
        )
        raise InputError(msg)
    return data


def read_input_text(path: str | os.PathLike[str], what: str, encoding: str = "utf-8") -> str:
    """:func:`read_input_bytes` decoded; invalid text is an :class:`InputError` too."""
    data = read_input_bytes(path, what)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as e:
        msg = f"{what} {path}: not {encoding} text (byte {e.start}: {e.reason})"
        raise InputError(msg) from None


#: Exact types that JSON writes as themselves (``to_jsonable`` passes them through).
_PLAIN = frozenset({int, str, bool, type(None)})


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and tuples to plain JSON types; NaN/inf become ``None``."""
    # Fast paths, the same result: a finite float or an integer/boolean array is its
    # tolist(), a list of plain items (or of finite floats) a copy of itself.
    if type(obj) is np.ndarray:
        kind = obj.dtype.kind
        if kind in "iub" or (kind == "f" and bool(np.isfinite(obj).all())):
            return obj.tolist()
    elif type(obj) is list:
        kinds = set(map(type, obj))
        if kinds <= _PLAIN or (kinds == {float} and all(map(math.isfinite, obj))):
            return list(obj)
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

    The folder must exist (a mistyped folder is an error, not a new folder). An existing
    symbolic link is written *through*: the file it points to is replaced and the link kept,
    as the shell's ``>`` does.
    """
    target = Path(path)
    if target.is_symlink():
        target = Path(os.path.realpath(target))
    parent = target.parent
    if not parent.is_dir():
        what_is = "is not a folder" if parent.exists() else "does not exist"
        msg = f"cannot write the {what} {target}: the folder {parent} {what_is}; create it first"
        raise InputError(msg)
    try:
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
    # An unwritable output (no permission, a directory in the way, a full disk) is the user's
    # to fix: one clean message, not a traceback. errno texts that mislead ("File exists" for a
    # file where a folder should be) are replaced by what is really wrong.
    reason = e.strerror or str(e)
    if target.is_dir():
        reason = "it is a folder"
    elif any(p.exists() and not p.is_dir() for p in target.parents):
        bad = next(p for p in reversed(target.parents) if p.exists() and not p.is_dir())
        reason = f"{bad} is a file, not a folder"
    return InputError(f"cannot write the {what} {target}: {reason}; choose a writable location")


_NUMBER_TYPES = frozenset({int, float, bool, type(None)})


def dumps_indented(data: Any, indent: int = 1) -> str:
    """``json.dumps(data, indent=indent, allow_nan=False)``, with every list of numbers on one
    line.

    Objects and lists of objects are indented as usual; a list whose items are all numbers
    (or null) is written by the C encoder in one piece. The bulk of an output file is such
    lists (speeds, breakpoints, per-point slack); with ``indent`` set, the json module writes
    everything with its pure-Python encoder, one number per line: 8.5 against 4.8 ms for a
    10,000-point solution (docs/performance.md). The same values: float text is ``repr`` in
    both encoders.

    Examples
    --------
    >>> print(dumps_indented({"a": [1, 2.5], "b": [{"c": None}], "d": {}}))
    {
     "a": [1, 2.5],
     "b": [
      {
       "c": null
      }
     ],
     "d": {}
    }
    """
    parts: list[str] = []
    dumps = json.dumps

    def put(v: Any, depth: int) -> None:
        if isinstance(v, dict) and v:
            brackets, items = "{}", [(dumps(str(k)) + ": ", x) for k, x in v.items()]
        elif isinstance(v, list) and v and not set(map(type, v)) <= _NUMBER_TYPES:
            brackets, items = "[]", [("", x) for x in v]
        else:  # a scalar, an empty container or a list of numbers: one piece
            parts.append(dumps(v, allow_nan=False))
            return
        inner = "\n" + " " * (indent * (depth + 1))
        parts.append(brackets[0])
        for k, (key, item) in enumerate(items):
            parts.append(("," if k else "") + inner + key)
            put(item, depth + 1)
        parts.append("\n" + " " * (indent * depth) + brackets[1])

    put(data, 0)
    return "".join(parts)


def write_json(
    path: str | os.PathLike[str], obj: Any, *, indent: int | None = 1, what: str = "file"
) -> Path:
    """Write ``obj`` as strict JSON (no NaN) atomically (errors as in :func:`atomic_write`).

    ``indent``: the document's structure indented (:func:`dumps_indented`), None: one line.
    """
    data = to_jsonable(obj)
    text = (json.dumps(data, allow_nan=False) if indent is None
            else dumps_indented(data, indent))
    return atomic_write(path, lambda p: p.write_text(text + "\n", encoding="utf-8"), what=what)
