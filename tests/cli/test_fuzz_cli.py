"""A CLI fuzz harness (issue 12): every subcommand and option against the error contract.

Each example starts from a valid command line (a small scenario with its solution and
simulation) and replaces one or two of its arguments or options with a value drawn from the
kinds a careless or hostile user gives: numbers of the right and wrong type, extremes,
NaN/inf, empty strings, long strings, folders, links to inputs, ``/dev/zero``, missing,
empty, garbage and unreadable files, outputs that are inputs. It runs as a child process
(``RLIMIT_AS`` 2 GiB, 30 s) and asserts the contract:

- exit status in {0, 2, 3, 4, 5, 6}, no traceback, no library-internal path;
- on error, exactly one stderr line ``persimon: error: ...`` that names the option, the value
  or the scenario field;
- on error nothing is written, and the inputs are unchanged byte for byte in every case.

The options come from the typer app itself, so a new option is fuzzed without editing this
file. ``run`` and ``demo`` are left out (they spawn processes / take minutes: their argument
checks are in test_hardening.py), and so are ``sweep`` and ``plot-sweep``, whose inputs are a
sweep file and a results table (tests/sweep checks their errors). The example budget is
fixed and derandomised for CI;
``PERSIMON_FUZZ_EXAMPLES`` raises it, ``PERSIMON_FUZZ_REPORT=file.json`` writes the counts by
kind, and ``PERSIMON_FUZZ_COLLECT=1`` records every violation instead of stopping at the
first.
"""

from __future__ import annotations

import collections
import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ._scenarios import ONE_ROBOT_10_CELLS as SCENARIO

EXAMPLES = int(os.environ.get("PERSIMON_FUZZ_EXAMPLES", "25"))
EXIT_CODES = {0, 2, 3, 4, 5, 6}

#: Valid command lines; ``{x}`` are files of the work folder. Outputs go into out/.
BASE: dict[str, list[str]] = {
    "coverage": ["{sc}", "-o", "{out}/c.json"],
    "solve": ["{sc}", "-o", "{out}/s.json"],
    "simulate": ["{sc}", "--solution", "{sol}", "--duration", "20", "-o", "{out}/sim.json",
                 "--no-progress"],
    "zones": ["{sc}", "-o", "{out}/z.json"],
    "plot": ["{sc}", "-o", "{out}/f.png", "--dpi", "30"],
    "animate": ["{sc}", "--simulation", "{sim}", "-o", "{out}/a.gif", "--frames", "2",
                "--dpi", "20", "--no-progress"],
    "report": ["{sc}", "--solution", "{sol}", "-o", "{out}/r.html", "--frames", "2",
               "--no-progress"],
    "replay": ["{sim}", "-o", "{out}/rep.json"],
    "agent": ["{sc}", "--solution", "{sol}", "--robot", "r1", "--duration", "2", "--speedup",
              "50", "--base-port", "{port}"],
    "clear-zone": ["--zone", "0", "--robot", "r1", "--connect", "tcp/127.0.0.1:9"],
    "check": ["{sc}"],
    "plan-paths": ["{sc}", "--robots", "1", "-o", "{out}/p.yaml"],
}
#: Options that make a valid agent run for a long time by design (until killed, or until a
#: runner's start message): their hang is the user's request, not a bug.
NOT_FUZZED = {("agent", "--duration"), ("agent", "--speedup"), ("agent", "--epoch"),
              ("agent", "--wait-start"), ("agent", "--exit-with-parent")}

#: Options that name outputs: what they name may be replaced when the command succeeds.
OUTPUT_OPTIONS = {"-o", "--output", "--npz", "--csv", "--log", "--replay-out", "--out", "--plot"}

NUMBERS = ["0", "-1", "1", "-5", "0.5", "1e300", "-1e300", "1e-300", "nan", "inf", "-inf",
           "100000", "1e9", "100000000", "2147483648", "1.5"]
TEXTS = ["", " ", "x", "r1", "é", "a" * 5000, "--", "-1e", "scale:", "shift:x", "scale:1e400",
         "../../etc", "tcp/127.0.0.1:99999", "bogus"]
PATHS = ["folder", "missing", "devzero", "link_to_sc", "sc", "sol", "sim", "empty", "garbage",
         "unreadable", "wrong_suffix", "through_file", "missing_folder", "out_folder"]
if os.geteuid() == 0:
    PATHS.remove("unreadable")  # root reads a mode-000 file


def _commands() -> dict[str, list[tuple[str, bool]]]:
    """Every (option or argument, is_flag) of every fuzzed command, from the typer app."""
    import typer.main

    from persimon.cli import app

    group: Any = typer.main.get_command(app)
    out = {}
    for name, cmd in group.commands.items():
        if name not in BASE:
            continue
        params = []
        for p in cmd.params:
            flag = bool(getattr(p, "is_flag", False))
            opt = p.opts[0] if p.opts[0].startswith("-") else p.name.upper()
            if (name, opt) not in NOT_FUZZED:
                params.append((opt, flag))
        out[name] = params
    return out


COMMANDS = _commands()
#: ``PERSIMON_FUZZ_COLLECT=1``: record every violation instead of stopping at the first.
COLLECT = os.environ.get("PERSIMON_FUZZ_COLLECT") == "1"
FAILED: list[str] = []
COUNTS: collections.Counter[str] = collections.Counter()
PASSED: collections.Counter[str] = collections.Counter()


def _make_files(d: Path) -> dict[str, str]:
    from typer.testing import CliRunner

    from persimon.cli import app

    (d / "sc.yaml").write_text(SCENARIO)
    r = CliRunner()
    assert r.invoke(app, ["solve", str(d / "sc.yaml"), "-o", str(d / "sol.json")]).exit_code == 0
    assert r.invoke(app, ["simulate", str(d / "sc.yaml"), "--solution", str(d / "sol.json"),
                          "--duration", "20", "-o", str(d / "sim.json")]).exit_code == 0
    (d / "folder").mkdir()
    (d / "out").mkdir()
    (d / "devzero.yaml").symlink_to("/dev/zero")
    (d / "link_to_sc.yaml").symlink_to(d / "sc.yaml")
    (d / "empty.json").write_text("")
    (d / "garbage.json").write_text("{garbage")
    (d / "unreadable.json").write_text("{}")
    (d / "unreadable.json").chmod(0)
    (d / "wrong_suffix.txt").write_text("x")
    return {
        "folder": str(d / "folder"), "missing": str(d / "missing.json"),
        "devzero": str(d / "devzero.yaml"), "link_to_sc": str(d / "link_to_sc.yaml"),
        "sc": str(d / "sc.yaml"), "sol": str(d / "sol.json"), "sim": str(d / "sim.json"),
        "empty": str(d / "empty.json"), "garbage": str(d / "garbage.json"),
        "unreadable": str(d / "unreadable.json"), "wrong_suffix": str(d / "wrong_suffix.txt"),
        "through_file": str(d / "sc.yaml" / "x.json"),
        "missing_folder": str(d / "nofolder" / "x.json"), "out_folder": str(d / "out"),
    }


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    d = tmp_path_factory.mktemp("fuzz")
    return d, _make_files(d)


def _snapshot(d: Path) -> dict[str, str]:
    snap = {}
    for p in sorted(d.rglob("*")):
        key = str(p.relative_to(d))
        if p.is_symlink():
            snap[key] = "link:" + os.readlink(p)
        elif p.is_dir():
            snap[key] = "dir"
        else:
            try:
                snap[key] = hashlib.sha256(p.read_bytes()).hexdigest()
            except OSError:
                snap[key] = "unreadable"
    return snap


def _limit() -> None:
    two_gib = 2 * 2**30
    resource.setrlimit(resource.RLIMIT_AS, (two_gib, two_gib))


@st.composite
def command_lines(draw: st.DrawFn) -> tuple[str, list[str], list[tuple[str, str, str]]]:
    name = draw(st.sampled_from(sorted(COMMANDS)))
    args = list(BASE[name])
    params = COMMANDS[name]
    n = draw(st.integers(1, 2))
    picks = draw(st.lists(st.sampled_from(params), min_size=n, max_size=n, unique=True))
    changes = []
    for opt, flag in picks:
        if flag:
            if opt not in args:
                args.append(opt)
            changes.append((opt, "flag", opt))
            continue
        kind = draw(st.sampled_from(["number", "text", "path"]))
        pool = {"number": NUMBERS, "text": TEXTS, "path": PATHS}[kind]
        value = draw(st.sampled_from(pool))
        token = "{" + value + "}" if kind == "path" else value
        if opt.isupper():  # the positional argument (SCENARIO, LOG) is always first
            args[0] = token
        elif opt in args or any(a == opt for a in args):
            i = args.index(opt)
            args[i + 1] = token
        else:
            args += [opt, token]
        changes.append((opt, kind, value))
    return name, args, changes


def _names_it(line: str, changes: list[tuple[str, str, str]], files: dict[str, str]) -> bool:
    fields = ("robots[", "points", "scenario", "--", "solution", "simulation", "log ")
    for opt, kind, value in changes:
        if opt in line or (opt.isupper() and opt.lower() in line.lower()):
            return True
        if kind == "path" and (files[value] in line or Path(files[value]).name in line):
            return True
        if kind != "path" and value and len(value) < 100 and value in line:
            return True
    # An error found later names the file or field it is about (a scenario field, the
    # solution's robots) rather than the option changed, e.g. a solution that is infeasible.
    return any(f in line for f in fields)


def _check(work: tuple[Path, dict[str, str]], name: str, args: list[str],
           changes: list[tuple[str, str, str]]) -> None:
    d, files = work
    for o in (d / "out").iterdir():
        if o.is_dir() and not o.is_symlink():
            shutil.rmtree(o)
        else:
            o.unlink()
    sub = dict(files, out=str(d / "out"), port=str(20000 + os.getpid() % 20000))
    argv = [a.format(**sub) if "{" in a else a for a in args]
    kinds = sorted({kind if kind == "flag" else f"{kind}:{value[:20]}"
                    for _, kind, value in changes})
    for k in kinds:
        COUNTS[k] += 1
    before = _snapshot(d)
    problems = []
    try:
        p = subprocess.run([sys.executable, "-m", "persimon", name, *argv], capture_output=True,
                           text=True, timeout=30, preexec_fn=_limit, cwd=d)
    except subprocess.TimeoutExpired:
        problems.append("timed out (30 s)")
        p = subprocess.CompletedProcess(argv, 124, "", "")
    after = _snapshot(d)
    where = f"persimon {name} {argv} -> {p.returncode}\n{p.stderr[-2000:]}"
    if p.returncode not in EXIT_CODES:
        problems.append(f"exit status {p.returncode}")
    for bad in ("Traceback", ".rs:", "site-packages"):
        if bad in p.stderr:
            problems.append(f"{bad} on stderr")
    # Files named as outputs may be written (on success); every other file is an input.
    written = {os.path.relpath(os.path.realpath(argv[i + 1]), os.path.realpath(d))
               for i, a in enumerate(argv[:-1]) if a in OUTPUT_OPTIONS}
    inputs = {k: v for k, v in before.items()
              if not k.startswith("out/") and k != "out" and k not in written}
    if {k: after.get(k) for k in inputs} != inputs:
        problems.append("an input changed")
    if p.returncode not in (0, 124):
        lines = [ln for ln in p.stderr.splitlines() if not ln.startswith("persimon: warning:")]
        if len(lines) != 1 or not lines[0].startswith("persimon: error: "):
            problems.append("not one 'persimon: error:' line")
        elif not _names_it(lines[0], changes, files):
            problems.append("the message names no option, value or field")
        if after != before:
            problems.append("something was written on error")
    if problems:
        FAILED.append(f"{'; '.join(problems)}: {where}")
        if not COLLECT:
            pytest.fail(f"{'; '.join(problems)}: {where}")
    else:
        for k in kinds:
            PASSED[k] += 1


@pytest.mark.timeout(max(900, 10 * EXAMPLES))
@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                 HealthCheck.data_too_large])
@given(line=command_lines())
def test_every_command_line_meets_the_error_contract(
    work: tuple[Path, dict[str, str]], line: tuple[str, list[str], list[tuple[str, str, str]]]
) -> None:
    name, args, changes = line
    _check(work, name, args, changes)


def test_zz_report_counts() -> None:
    """Write the counts by kind (for the issue's note) when asked; also a sanity floor."""
    report = os.environ.get("PERSIMON_FUZZ_REPORT")
    if report:
        Path(report).write_text(json.dumps(
            {"tried": dict(sorted(COUNTS.items())), "met": dict(sorted(PASSED.items())),
             "examples": EXAMPLES, "failures": FAILED}, indent=1))
    if COUNTS:  # the fuzz test ran in this session
        assert sum(COUNTS.values()) >= EXAMPLES
