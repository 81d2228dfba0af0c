"""persimon sweep: spec validation, hand-checked rows, Dask against serial, resume."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("joblib")

from persimon.errors import InputError
from persimon.sweep import load_sweep, read_rows, run_sweep, sweep_from_dict

ROOT = Path(__file__).resolve().parents[2]
MINIMAL = str(ROOT / "examples" / "minimal.yaml")
DEMO = str(ROOT / "src" / "persimon" / "demo" / "scenario.yaml")


def _strip(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """Rows without the wall-clock column (the only one that may differ between runs)."""
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def test_margin_shifts_by_the_production_change(tmp_path: Path) -> None:
    # examples/minimal.yaml has a uniform production p = 0.1, so the margin
    # B = max_v min_q (Σ c τ / T) - s p of production scale s moves by exactly
    # (1 - s) p with the same optimal controllers: B(0.5) - B(1) = 0.05, B(1) - B(2) = 0.1.
    spec = sweep_from_dict({"scenario": MINIMAL, "duration": 100,
                            "grid": {"production_scale": [0.5, 1.0, 2.0]}})
    run_sweep(spec, tmp_path / "r.csv")
    rows = read_rows(tmp_path / "r.csv")
    b = [float(r["margin"]) for r in rows]
    assert [r["status"] for r in rows] == ["optimal"] * 3
    assert b[0] - b[1] == pytest.approx(0.05, abs=1e-6)
    assert b[1] - b[2] == pytest.approx(0.1, abs=1e-6)
    assert rows[1]["periods"].split()[0].startswith("r1=")


def test_robot_subset_bad_points_and_true_production_error(tmp_path: Path) -> None:
    spec = sweep_from_dict({"scenario": MINIMAL, "duration": 2000,
                            "grid": {"robots": [["r1"], ["r1", "r2"], ["nobody"]],
                                     "true_production_error_margin": [1.5]}})
    run_sweep(spec, tmp_path / "r.csv")
    rows = read_rows(tmp_path / "r.csv")
    assert rows[0]["robots"] == "r1"
    assert rows[0]["periods"].startswith("r1=")
    assert "r2=" not in rows[0]["periods"]
    # An unknown robot is one invalid row with the scenario's message, not a crash.
    assert rows[2]["status"] == "invalid"
    assert "no robot named 'nobody'" in rows[2]["message"]
    # With the true production 1.5 B above the design the field grows without bound: after
    # 2000 s the peak is far above the design peak of the same controllers.
    ok = sweep_from_dict({"scenario": MINIMAL, "duration": 2000,
                          "grid": {"robots": [["r1", "r2"]]}})
    run_sweep(ok, tmp_path / "ok.csv")
    assert float(rows[1]["peak"]) > 10 * float(read_rows(tmp_path / "ok.csv")[0]["peak"])


def test_seeded_sample_is_reproducible() -> None:
    doc = {"scenario": MINIMAL, "sample": {"count": 5, "seed": 3, "parameters": {
        "production_scale": {"uniform": [0.5, 2.0]}, "basis_count": {"integers": [5, 30]},
        "objective": ["margin"]}}}
    a, b = sweep_from_dict(doc), sweep_from_dict(doc)
    assert [p.values for p in a.points] == [p.values for p in b.points]
    assert all(0.5 <= p.values["production_scale"] < 2.0 for p in a.points)
    doc["sample"]["seed"] = 4  # type: ignore[index]
    assert [p.values for p in sweep_from_dict(doc).points] != [p.values for p in a.points]


@pytest.mark.parametrize(("doc", "match"), [
    ({"grid": {"speed": [1]}}, "unknown parameter 'speed'"),
    ({"grid": {"production_scale": [0]}}, r"production_scale\[0\] must be a number > 0"),
    ({"grid": {"production_scale": [1]}, "sample": {}}, "exactly one of grid"),
    ({"grid": {"random_production_seed": [1]}}, "needs random_production"),
    ({"grid": {"objective": ["fastest"]}}, "must be one of margin, minmax"),
    ({"grid": {"production_scale": [1]}, "duration": -1}, "duration must be a time > 0"),
    ({"sample": {"count": 2, "parameters": {"footprint_radius": {"normal": [1, 2]}}}},
     "unknown distribution 'normal'"),
])
def test_bad_sweep_files_name_the_field(doc: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        sweep_from_dict({"scenario": MINIMAL, **doc})


def test_cli_errors_are_one_line(tmp_path: Path) -> None:
    f = tmp_path / "s.yaml"
    f.write_text("scenario: nowhere.yaml\ngrid: {production_scale: [1]}\n")
    out = subprocess.run([sys.executable, "-m", "persimon", "sweep", str(f), "-o",
                          str(tmp_path / "r.csv")], capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        f"persimon: error: {f}: sweep.scenario: no file {tmp_path / 'nowhere.yaml'}"]
    assert not (tmp_path / "r.csv").exists()


def _demo_spec(tmp_path: Path, n: int) -> Path:
    f = tmp_path / "demo.yaml"
    scales = ", ".join(str(0.5 + 0.1 * i) for i in range(n))
    f.write_text(f"scenario: {DEMO}\nduration: 600\ngrid:\n  production_scale: [{scales}]\n")
    return f


@pytest.mark.slow
def test_local_cluster_gives_the_serial_table_and_retries_a_killed_worker(
        tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    spec = load_sweep(_demo_spec(tmp_path, 4))
    run_sweep(spec, tmp_path / "serial.csv")
    serial = read_rows(tmp_path / "serial.csv")
    assert len(serial) == 4
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        pids = client.run(os.getpid)
        assert len(set(pids.values())) == 2
        run_sweep(spec, tmp_path / "dask.csv", dask=cluster.scheduler_address)
        assert _strip(read_rows(tmp_path / "dask.csv")) == _strip(serial)
        # Kill one worker process (SIGKILL) while it computes a point; the scheduler
        # gives its tasks to the survivor (or the restarted worker) and the table is whole.
        killed: list[int] = []

        def kill_when_busy() -> None:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                busy = [w for w, tasks in client.processing().items() if tasks]
                if busy:
                    pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                    time.sleep(0.2)
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                    return
                time.sleep(0.05)

        t = threading.Thread(target=kill_when_busy)
        t.start()
        run_sweep(spec, tmp_path / "killed.csv", dask=cluster.scheduler_address)
        t.join()
        assert killed, "no worker was busy to kill"
        assert _strip(read_rows(tmp_path / "killed.csv")) == _strip(serial)


@pytest.mark.slow
def test_interrupted_sweep_resumes_without_recomputing(tmp_path: Path) -> None:
    f = _demo_spec(tmp_path, 4)
    out = tmp_path / "r.csv"
    cmd = [sys.executable, "-m", "persimon", "sweep", str(f), "-o", str(out), "--no-progress"]
    # A shell's background job starts with SIGINT ignored, and a child keeps an ignored
    # signal across exec (then Python installs no KeyboardInterrupt handler): with a handler
    # set here the child starts with the default disposition, as from a terminal.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    finally:
        signal.signal(signal.SIGINT, previous)
    deadline = time.monotonic() + 120
    while len(read_rows(out)) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    kept = read_rows(out)
    assert 2 <= len(kept) < 4
    assert "run the same command again to resume" in err
    again = subprocess.run(cmd, capture_output=True, text=True, check=True)
    n = len(kept)
    assert again.stdout.strip() == f"{out}: 4 points, {4 - n} computed, {n} already done"
    rows = read_rows(out)
    assert [r["index"] for r in rows] == [str(i) for i in range(4)]
    # The kept rows are the same rows (their timing too: they were not run again).
    by_index = {r["index"]: r for r in rows}
    assert all(by_index[r["index"]] == r for r in kept)


@pytest.mark.parametrize(
    "name", sorted(p.name for p in (ROOT / "examples" / "sweeps").glob("*.yaml")))
def test_example_sweep_files_load(name: str) -> None:
    spec = load_sweep(ROOT / "examples" / "sweeps" / name)
    assert spec.points


def test_avoidance_point_waits_and_matches_the_supervisor(tmp_path: Path) -> None:
    # One point of the policy sweep: plan with waiting, supervise, simulate with the stops.
    # The oracle is the same pipeline called directly (avoidance_plan, supervise, simulate).
    from persimon.avoidance import plan_with_avoidance, supervise
    from persimon.scenario import load_scenario
    from persimon.sim import simulate

    f = tmp_path / "p.yaml"
    f.write_text(f"scenario: {ROOT / 'examples' / 'sweeps' / 'scenarios' / 'two_loops.yaml'}\n"
                 "duration: 1000\navoid_collisions: true\ngrid: {policy: [fcfs]}\n")
    run_sweep(load_sweep(f), tmp_path / "r.csv")
    (row,) = read_rows(tmp_path / "r.csv")
    sc = load_scenario(ROOT / "examples" / "sweeps" / "scenarios" / "two_loops.yaml")
    sol, _ = plan_with_avoidance(sc, policy="fcfs")
    run = supervise(sc, {r.name: r.profile for r in sol.robots}, 1000.0, policy="fcfs")
    sim = simulate(sc, run.trajectories, 1000.0)
    assert float(row["waits"]) == sum(run.stop_time(n) for n in run.trajectories) > 0
    assert float(row["peak"]) == sim.peak_field
    assert float(row["margin"]) == sol.stability_margin


@pytest.mark.slow
def test_unreachable_scheduler_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again: nothing listens there
    out = tmp_path / "r.csv"
    res = subprocess.run([sys.executable, "-m", "persimon", "sweep",
                          str(ROOT / "examples" / "sweeps" / "minimal_grid.yaml"), "-o", str(out),
                          "--dask", f"tcp://127.0.0.1:{port}", "--no-progress"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith(f"persimon: error: --dask tcp://127.0.0.1:{port}: cannot reach")
    assert not out.exists()


def test_plot_sweep_draws_the_table(tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    from persimon.sweep._plot import plot_sweep

    rows = [{"a": "2", "b": "0.5", "g": "x"}, {"a": "1", "b": "0.25", "g": "x"},
            {"a": "1", "b": "", "g": "y"}, {"a": "3", "b": "9", "g": "y"}]
    ax = Figure().add_subplot()
    lines = plot_sweep(rows, "a", "b", group="g", ax=ax)
    # Sorted by x within each group; a row without y is left out.
    assert [ln.get_label() for ln in lines] == ["g = x", "g = y"]
    assert lines[0].get_xdata().tolist() == [1.0, 2.0]
    assert lines[0].get_ydata().tolist() == [0.25, 0.5]
    assert lines[1].get_xdata().tolist() == [3.0]
    spec = sweep_from_dict({"scenario": MINIMAL, "duration": 50,
                            "grid": {"production_scale": [1.0, 2.0]}})
    run_sweep(spec, tmp_path / "r.csv")
    out = subprocess.run([sys.executable, "-m", "persimon", "plot-sweep", str(tmp_path / "r.csv"),
                          "--x", "production_scale", "--y", "margin", "-o",
                          str(tmp_path / "f.png")], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"wrote {tmp_path / 'f.png'}"
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_dash_sweep_is_the_issue_interface(tmp_path: Path) -> None:
    # `persimon plot --sweep results.csv --x … --y …` (the interface other tools use) draws
    # the same figure as plot-sweep; mixing it with a scenario or omitting --y is exit 2.
    spec = sweep_from_dict({"scenario": MINIMAL, "duration": 50,
                            "grid": {"production_scale": [1.0, 2.0]}})
    run_sweep(spec, tmp_path / "r.csv")
    base = [sys.executable, "-m", "persimon", "plot", "--sweep", str(tmp_path / "r.csv")]
    out = subprocess.run([*base, "--x", "production_scale", "--y", "margin", "-o",
                          str(tmp_path / "f.png")], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"wrote {tmp_path / 'f.png'}"
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for extra, text in ((["--x", "production_scale", "-o", str(tmp_path / "g.png")],
                         "--sweep needs --x COLUMN and --y COLUMN"),
                        ([str(MINIMAL), "--x", "a", "--y", "b", "-o", str(tmp_path / "g.png")],
                         "drop the scenario")):
        p = subprocess.run([*base, *extra], capture_output=True, text=True, check=False)
        assert p.returncode == 2
        assert p.stderr.startswith("persimon: error:")
        assert text in p.stderr
    assert not (tmp_path / "g.png").exists()
