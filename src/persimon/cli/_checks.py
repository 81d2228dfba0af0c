"""Argument checks shared by every command, run before any heavy import or any work.

One place decides what an input and an output may be (``docs/limits.md``):

- every input file is a regular, readable file within the input size limit
  (:func:`persimon._io.check_input_file`);
- every output is a file name in an existing folder, is not a folder itself, is not one of the
  same command's inputs (compared through links, ``..`` and hard links), and no two outputs are
  the same file;
- every number option is finite and inside its range; every option that decides an
  allocation is checked against the memory limit with the estimate in the message.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

from persimon._io import check_input_file
from persimon.errors import InputError

__all__ = [
    "check_endpoints",
    "check_inputs",
    "check_number",
    "check_outputs",
    "check_port",
    "check_session",
    "scenario_fields",
]

PathArg = Path | str | Iterable[Path | str] | None


def _paths(value: PathArg) -> list[Path]:
    if value is None:
        return []
    if isinstance(value, Path | str):
        return [Path(value)]
    return [Path(v) for v in value]


def check_inputs(inputs: Mapping[str, PathArg]) -> None:
    """Check every input file (``{"--solution": path, ...}``) before anything is read."""
    for option, value in inputs.items():
        for p in _paths(value):
            check_input_file(p, option)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        # One of them does not exist (yet): compare where they would resolve to.
        return os.path.realpath(a) == os.path.realpath(b)


def check_outputs(outputs: Mapping[str, PathArg], inputs: Mapping[str, PathArg]) -> None:
    """Refuse outputs that would destroy an input, be a folder, or land in no folder.

    An output that is an existing symbolic link is written through (the file it points to is
    replaced, the link kept), so the comparison with the inputs is made on what the link
    points to.
    """
    seen: list[tuple[str, Path]] = []
    ins = [(opt, p) for opt, v in inputs.items() for p in _paths(v)]
    for option, value in outputs.items():
        for out in _paths(value):
            if out.is_dir():
                msg = f"{option} {out}: is a folder; give a file name"
                raise InputError(msg)
            parent = Path(os.path.realpath(out)).parent if out.is_symlink() else out.parent
            if not parent.is_dir():
                bad = next((q for q in (parent, *parent.parents) if q.exists()), None)
                if bad is not None and not bad.is_dir():
                    msg = f"{option} {out}: {bad} is a file, not a folder"
                else:
                    msg = f"{option} {out}: the folder {parent} does not exist; create it first"
                raise InputError(msg)
            if not os.access(parent, os.W_OK | os.X_OK):
                msg = f"{option} {out}: the folder {parent} is not writable"
                raise InputError(msg)
            for in_opt, p in ins:
                if _same_file(out, p):
                    msg = (
                        f"{option} {out}: is the same file as the input {in_opt} {p}; writing "
                        "it would destroy the input, so nothing was written; choose another name"
                    )
                    raise InputError(msg)
            for other_opt, q in seen:
                if _same_file(out, q):
                    msg = f"{option} {out}: is the same file as {other_opt} {q}; give two names"
                    raise InputError(msg)
            seen.append((option, out))


def check_number(
    option: str,
    value: float | None,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
    allow_inf: bool = False,
    kind: str = "",
) -> None:
    """Refuse NaN, infinities (unless ``allow_inf``) and values outside ``[low, high]``.

    ``low_open`` / ``high_open`` exclude the bound itself. ``None`` (option not given) passes.
    ``kind`` names what is expected (``"a time"``; default: a finite number).
    """
    if value is None:
        return
    v = float(value)
    u = f" {unit}" if unit else ""
    lo = "" if low is None else f"{'>' if low_open else '>='} {low:g}{u}"
    hi = "" if high is None else f"{'<' if high_open else '<='} {high:g}{u}"
    expected = " and ".join(x for x in (lo, hi) if x)
    bad = math.isnan(v) or (math.isinf(v) and not allow_inf)
    if low is not None:
        bad = bad or v < low or (low_open and v == low)
    if high is not None:
        bad = bad or v > high or (high_open and v == high)
    if bad:
        kind = kind or ("a number" if allow_inf else "a finite number")
        msg = f"{option} must be {' '.join(x for x in (kind, expected) if x)} (got {value})"
        raise InputError(msg)


def check_adaptive(adaptive: bool, prior: str | None, why: str, without: str | None = None
                   ) -> str:
    """``--adaptive`` and ``--prior`` come together (simulate, agent, run); returns the prior.

    ``without``: the option named when ``--adaptive`` is missing (default ``--prior PRIOR``);
    ``why``: the reason, e.g. "only adaptive robots estimate and re-plan".
    """
    if not adaptive:
        msg = f"{without or f'--prior {prior}'} needs --adaptive ({why})"
        raise InputError(msg)
    if prior is None:
        msg = "--adaptive needs --prior scale:K or a file with one production rate per point"
        raise InputError(msg)
    return prior


def check_port(option: str, port: int | None, count: int = 1) -> None:
    """A TCP port range ``[port, port + count)`` inside 1..65535."""
    if port is None:
        return
    if not 1 <= port <= 65536 - count:
        msg = (
            f"{option} must be a port in 1..{65536 - count} so that {count} consecutive ports "
            f"fit below 65536 (got {port})"
        )
        raise InputError(msg)


def check_session(option: str, session: str) -> None:
    """A session name is one Zenoh key chunk: letters, digits, ``_ . -`` (it names keys)."""
    import re

    if not re.fullmatch(r"[A-Za-z0-9_.\-]{1,200}", session):
        msg = (
            f"{option} {session!r}: a session name is 1 to 200 letters, digits, '_', '.' or '-' "
            "(it becomes part of every message key)"
        )
        raise InputError(msg)


def check_endpoints(option: str, endpoints: Iterable[str] | None) -> None:
    """Zenoh endpoints of the form ``<tcp|udp|tls|quic>/<host>:<port>`` with a valid port."""
    for ep in endpoints or ():
        proto, sep, rest = ep.partition("/")
        host, colon, port = rest.rpartition(":")
        ok = bool(sep and colon and host) and proto in ("tcp", "udp", "tls", "quic", "ws")
        ok = ok and port.isdigit() and 0 <= int(port) <= 65535
        if not ok:
            msg = (
                f"{option} {ep!r}: expected a Zenoh endpoint <protocol>/<host>:<port> with a "
                "port in 0..65535, e.g. tcp/127.0.0.1:7447"
            )
            raise InputError(msg)


@contextlib.contextmanager
def scenario_fields(source: Path) -> Iterator[None]:
    """Prefix the scenario file to errors raised later that name one of its fields.

    The library reports ``robots[0].speed.min ...`` when a solver finds the problem; the
    user needs to know which file that field is in, as for errors found while loading.
    """
    try:
        yield
    except InputError as e:
        text = str(e)
        if text.startswith(("robots[", "points", "avoidance")):
            raise type(e)(f"{source}: {text}") from None
        raise
