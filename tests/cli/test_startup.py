"""Start-up cost: a command imports only the modules its work needs (docs/performance.md).

Each check runs the command in a fresh interpreter (``sys.modules`` of the test process is
shared with every other test) and lists which heavy modules it left behind.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MINIMAL = ROOT / "examples" / "minimal.yaml"

#: Modules that `persimon solve` on polylines with rectangular cells never calls into: the
#: spline interpolants and scipy.optimize under them (~0.1 s to import), scipy.spatial (the
#: coverage grid replaced its KD-tree; ~0.1 s with scipy.linalg and scipy.special), plotting,
#: the compiled kernels (numba is only for >= 20,000 points), shapely (GeoJSON/polygon
#: sources).
NOT_FOR_A_RECTANGULAR_SOLVE = (
    "scipy.interpolate", "scipy.optimize", "scipy.spatial", "scipy.linalg", "scipy.special",
    # The margin LP is built with persimon._sparse: no scipy at all (0.1 s of import).
    "scipy.sparse", "scipy",
    "matplotlib", "numba", "shapely",
    # stdout is a pipe: the summary table is drawn without rich (persimon.cli._table);
    # np.unique's first call imports numpy.ma (persimon._arrays.unique does not).
    "rich", "numpy.ma",
    # Gauss-Legendre nodes for smooth paths only (geometry._smooth computes them on first use).
    "numpy.polynomial",
)


def _modules_after(argv: list[str], watch: tuple[str, ...]) -> dict[str, bool]:
    code = (
        "import json, sys\n"
        "from persimon.cli import main\n"
        f"sys.argv = {['persimon', *argv]!r}\n"
        "try:\n    main()\nexcept SystemExit as e:\n    assert e.code in (0, None), e.code\n"
        f"print(json.dumps({{m: m in sys.modules for m in {list(watch)!r}}}))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    loaded: dict[str, bool] = json.loads(p.stdout.strip().splitlines()[-1])
    return loaded


def test_the_console_script_prints_and_writes_everything_before_it_exits(tmp_path: Path) -> None:
    # main() freezes the collector before exiting (the exit skips collecting what the command
    # allocated): the whole table reaches a pipe and the file is complete, exit status 0.
    out = tmp_path / "s.json"
    p = subprocess.run([sys.executable, "-m", "persimon", "solve", str(MINIMAL), "-o", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.rstrip().splitlines()[-1].startswith("binding points: ")
    assert "│ r2 " in p.stdout
    assert json.loads(out.read_text())["status"] == "optimal"
    bad = subprocess.run([sys.executable, "-m", "persimon", "solve", str(MINIMAL), "-o",
                          str(tmp_path / "s.txt")], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.startswith("persimon: error: --output")


def test_a_rectangular_solve_imports_no_scipy_and_no_plotting(
    tmp_path: Path,
) -> None:
    out = tmp_path / "s.json"
    loaded = _modules_after(["solve", str(MINIMAL), "-o", str(out)],
                            (*NOT_FOR_A_RECTANGULAR_SOLVE, "highspy"))
    assert json.loads(out.read_text())["status"] == "optimal"
    # The module the solve does use is there: the check sees the real process.
    assert loaded.pop("highspy")
    assert not any(loaded.values()), sorted(m for m, v in loaded.items() if v)


def test_a_spline_path_and_a_bspline_basis_import_scipy_interpolate_when_they_need_it(
    tmp_path: Path,
) -> None:
    # The lazy imports still happen where the work needs them: a spline path (CubicSpline)
    # and a B-spline basis (BSpline) solve and verify.
    scen = tmp_path / "sc.yaml"
    scen.write_text(MINIMAL.read_text().replace(
        "path: {waypoints: [[-1, -0.5], [5, -0.5], [5, 0.5], [-1, 0.5]]}",
        "path: {spline: {control_points: [[-1, 0], [0, -0.4], [2, -0.4], [4, -0.4], [5, 0], "
        "[4, 0.4], [2, 0.4], [0, 0.4]]}}",
    ))
    assert "spline:" in scen.read_text()
    out = tmp_path / "s.json"
    loaded = _modules_after(["solve", str(scen), "-o", str(out), "--basis", "bspline"],
                            ("scipy.interpolate", "numpy.polynomial"))
    assert loaded == {"scipy.interpolate": True, "numpy.polynomial": True}
    assert json.loads(out.read_text())["status"] == "optimal"


# ------------------------------------------------------------- one command's parameters


ARGVS = [
    ["solve", "--help"],
    ["solve"],
    ["solve", str(MINIMAL)],
    ["solve", str(MINIMAL), "-o", "x.txt"],
    ["solve", str(MINIMAL), "-o", "x.json", "--bogus"],
    ["solve", str(MINIMAL), "-o", "x.json", "--count", "abc"],
    ["simulate"],
    ["run", "--help"],
    ["plan-paths", "--help"],
    ["coverage", str(MINIMAL), "-o", "{tmp}/c.json"],
]


def test_app_for_builds_only_the_named_command() -> None:
    import typer.main

    from persimon.cli import app
    from persimon.cli._app import app_for

    group = typer.main.get_command(app_for(["solve", "x.yaml"]))
    assert list(group.commands) == ["solve"]  # type: ignore[attr-defined]
    for argv in ([], ["--help"], ["solv"], ["--version", "solve"]):
        assert app_for(argv) is app  # help, suggestions and errors of the full application


@pytest.mark.parametrize("argv", ARGVS, ids=" ".join)
def test_one_command_group_answers_like_the_full_application(
    argv: list[str], tmp_path: Path
) -> None:
    from typer.testing import CliRunner

    from persimon.cli import app
    from persimon.cli._app import app_for

    args = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    one = CliRunner().invoke(app_for(args), args, prog_name="persimon")
    full = CliRunner().invoke(app, args, prog_name="persimon")
    assert app_for(args) is not app
    assert (one.exit_code, one.stdout, one.stderr) == (full.exit_code, full.stdout, full.stderr)


def test_the_app_called_in_process_leaves_the_garbage_collector_as_it_was(
    tmp_path: Path,
) -> None:
    # Only main() (a `persimon` process that ends with the command) freezes what imports
    # allocated; a caller of the app in its own process keeps an untouched collector.
    import gc

    from typer.testing import CliRunner

    from persimon.cli import app

    frozen = gc.get_freeze_count()
    assert gc.isenabled()
    r = CliRunner().invoke(app, ["solve", str(MINIMAL), "-o", str(tmp_path / "s.json")])
    assert r.exit_code == 0, r.output
    assert gc.isenabled()
    assert gc.get_freeze_count() == frozen


# ------------------------------------------------------------- the console script's process


def _entry(code_before: str, argv: list[str], env: dict[str, str] | None = None
           ) -> subprocess.CompletedProcess[str]:
    import os

    code = (f"import sys\n{code_before}\nsys.argv = {['persimon', *argv]!r}\n"
            "from persimon.cli import entry\nentry()\n")
    e = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    e.update(env or {})
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, env=e)


def test_the_console_scripts_exit_runs_atexit_handlers_and_keeps_the_status(
    tmp_path: Path,
) -> None:
    # entry() ends the process itself (no interpreter teardown) but runs what the exit would:
    # atexit handlers, here one registered before the command, after the command's output.
    out = tmp_path / "s.json"
    before = "import atexit\natexit.register(lambda: print('atexit ran', flush=True))"
    ok = _entry(before, ["solve", str(MINIMAL), "-o", str(out)])
    assert ok.returncode == 0, ok.stderr
    lines = ok.stdout.rstrip().splitlines()
    assert lines[-1] == "atexit ran"
    assert lines[-2].startswith("binding points: ")
    assert json.loads(out.read_text())["status"] == "optimal"
    bad = _entry(before, ["solve", str(MINIMAL), "-o", str(tmp_path / "s.txt")])
    assert bad.returncode == 2
    assert bad.stderr.startswith("persimon: error: --output")
    assert bad.stdout.rstrip().splitlines()[-1] == "atexit ran"


def test_the_console_script_waits_for_a_live_thread_as_the_ordinary_exit_does(
    tmp_path: Path,
) -> None:
    # Another thread alive at the end: the ordinary exit (it joins non-daemon threads), so a
    # thread's last output is not cut off.
    before = ("import threading, time\n"
              "threading.Thread(target=lambda: (time.sleep(1.0), print('thread done', "
              "flush=True))).start()")
    p = _entry(before, ["solve", str(MINIMAL), "-o", str(tmp_path / "s.json")])
    assert p.returncode == 0, p.stderr
    assert p.stdout.rstrip().splitlines()[-1] == "thread done"


def test_the_cli_runs_openblas_on_one_thread_unless_the_user_chose(tmp_path: Path) -> None:
    show = "import atexit, os\natexit.register(lambda: print(os.environ['OPENBLAS_NUM_THREADS']))"
    argv = ["solve", str(MINIMAL), "-o", str(tmp_path / "s.json")]
    assert _entry(show, argv).stdout.rstrip().splitlines()[-1] == "1"
    chosen = _entry(show, argv, {"OPENBLAS_NUM_THREADS": "2"})
    assert chosen.stdout.rstrip().splitlines()[-1] == "2"


def test_the_command_table_names_the_module_of_every_command() -> None:
    # main() imports only the named command's module (cli.COMMANDS): the table must list
    # every registered command, each with the module that registers it.
    from persimon.cli import COMMANDS, app

    registered = {c.name: c.callback.__module__ for c in app.registered_commands}
    assert registered == {name: f"persimon.cli.{mod}" for name, mod in COMMANDS.items()}


def test_a_solve_process_imports_only_the_solve_commands_module(tmp_path: Path) -> None:
    others = tuple(f"persimon.cli.{m}" for m in
                   ("_coverage", "_simulate", "_zones", "_visual", "_demo", "_runtime",
                    "_sweep", "_check", "_plan_paths"))
    loaded = _modules_after(["solve", str(MINIMAL), "-o", str(tmp_path / "s.json")],
                            (*others, "persimon.cli._solve"))
    assert loaded.pop("persimon.cli._solve")
    assert not any(loaded.values()), sorted(m for m, v in loaded.items() if v)
