"""Fault tests with real agent processes talking Zenoh over loopback.

Scenario ``data/chain.yaml``: a crosses b (zone 0), b crosses c (zone 1), constant 1 m/s.
Every test bounds its own wall time (pytest-timeout) and the Runner kills every agent
process group on exit, whatever happens.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from persimon.runtime import Faults, Monitor, Runner, clear_zone, read_log

from .logcheck import check_separation, check_waiting

pytestmark = [pytest.mark.network, pytest.mark.timeout(90)]

DATA = Path(__file__).parent / "data"
SCENARIO, SOLUTION = DATA / "chain.yaml", DATA / "chain_solution.json"
L = 9.414588539856927
# Zone table of data/chain.yaml with the default tracking margin (header comment there).
ZONE_ARCS = {0: {"a": (8.279, 10.550), "b": (3.574, 5.840)},
             1: {"b": (8.279, 10.550), "c": (3.574, 5.840)}}
SPEEDUP = 15.0
REQUEST_LEAD = 0.05
AGENT_ARGS = ["--request-lead", str(REQUEST_LEAD)]
# A dead robot outside a zone is excused once `settle` (0.5 wall s) has passed: until then
# it blocks, by design; the waiting bound is checked outside that window (simulated s).
SETTLE_SIM = (0.5 + 0.5) * SPEEDUP


def inside(arc: tuple[float, float], s: float) -> bool:
    return (s - arc[0]) % L < arc[1] - arc[0]


def poses(log: Path) -> dict[str, list[tuple[float, float, int]]]:
    """(t, s, incarnation) samples per robot, from the log alone."""
    out: dict[str, list[tuple[float, float, int]]] = {"a": [], "b": [], "c": []}
    for rec in read_log(log):
        if rec["type"] == "pose":
            out[rec["robot"]] += [(t, s, rec["inc"]) for t, s in zip(rec["t"], rec["s"],
                                                                     strict=True)]
    return out


def visits(samples: list[tuple[float, float, int]], arc: tuple[float, float]
           ) -> list[tuple[float, float]]:
    """Time intervals during which the reference was inside ``arc``."""
    out, start, last = [], None, None
    for t, s, _ in samples:
        if inside(arc, s):
            start = t if start is None else start
            last = t
        elif start is not None:
            out.append((start, last))
            start = None
    if start is not None:
        out.append((start, last))
    return out


def assert_mutual_exclusion(log: Path) -> None:
    # Independent of the protocol's own bookkeeping: from the logged arc lengths and the zone
    # table, no two robots' occupancy intervals of one zone overlap (0.1 s sampling slack).
    p = poses(log)
    for zone, arcs in ZONE_ARCS.items():
        (n1, a1), (n2, a2) = arcs.items()
        for s1, e1 in visits(p[n1], a1):
            for s2, e2 in visits(p[n2], a2):
                assert e1 < s2 + 0.2 or e2 < s1 + 0.2, (zone, n1, (s1, e1), n2, (s2, e2))


def laps_after(samples: list[tuple[float, float, int]], t0: float) -> float:
    later = [s for t, s, _ in samples if t >= t0]
    return (later[-1] - later[0]) / L if len(later) > 1 else 0.0


@pytest.fixture
def runner_factory(tmp_path: Path):
    made: list[Runner] = []

    def make(duration: float, **kw) -> Runner:
        r = Runner(SCENARIO, SOLUTION, duration, speedup=SPEEDUP, log=tmp_path / "run.jsonl",
                   agent_args=AGENT_ARGS, **kw)
        made.append(r)
        return r.start()

    yield make
    for r in made:
        r.close()  # kills every agent's process group


def at(name: str, cond) -> object:
    """A monitor predicate on robot ``name``'s latest stage and arc length."""
    def check(m: Monitor) -> bool:
        tr = m.tracks[m.index[name]]
        return bool(tr.s) and cond(m.state[name], tr.s[-1] % L)
    return check


def test_kill_outside_every_zone_others_go_on(runner_factory) -> None:
    r = runner_factory(150.0)
    assert r.wait(until=lambda m: m.sim_time() > 20 and at(
        "a", lambda st, s: st == "ahead" and 1.5 < s < 4.5)(m), timeout=40)
    t_kill = r.sim_time()
    r.kill("a")
    res = r.finish()
    p = poses(r.log_path)
    assert 1.14 < p["a"][-1][1] % L < 7.0  # a died outside its zone (and before asking)
    assert not res.collisions
    assert_mutual_exclusion(r.log_path)
    # b still passes zone 0 (a no longer counts) and both others keep lapping.
    assert any(s > t_kill + 10 for s, _ in visits(p["b"], ZONE_ARCS[0]["b"]))
    assert laps_after(p["b"], t_kill) > 5
    assert laps_after(p["c"], t_kill) > 5
    # From the log alone (no runtime code): separation and the waiting bound.
    check_separation(r.log_path)
    check_waiting(r.log_path, REQUEST_LEAD, exclude=(t_kill - 1.0, t_kill + SETTLE_SIM))


def test_kill_inside_a_zone_blocks_it_until_cleared(runner_factory) -> None:
    r = runner_factory(200.0)
    arc = ZONE_ARCS[0]["a"]
    assert r.wait(until=lambda m: m.sim_time() > 20 and at(
        "a", lambda st, s: st == "inside" and (s - arc[0]) % L < 0.8)(m), timeout=40)
    t_kill = r.sim_time()
    r.kill("a")
    # Nobody enters zone 0 for a while: b waits at its stop point, c goes on.
    r.wait(t_kill + 90, timeout=30)
    p = poses(r.log_path)
    assert inside(arc, p["a"][-1][1])  # a really died inside zone 0
    assert not any(e > t_kill for _, e in visits(p["b"], ZONE_ARCS[0]["b"]))
    b_s = [s for t, s, _ in p["b"] if t > t_kill + 30]
    assert max(b_s) - min(b_s) < 1e-6  # b stands still...
    assert (3.5741 - min(b_s) % L) == pytest.approx(0.3, abs=0.05)  # ...at its stop point
    assert laps_after(p["c"], t_kill) > 5
    # The operator declares a out of zone 0: b goes through.
    n = len(r.names)
    t_clear = r.sim_time()
    clear_zone(r.session, 0, "a", [f"tcp/127.0.0.1:{r.base_port + k}" for k in range(n)],
               listen=[f"tcp/127.0.0.1:{r.base_port + n + 1}"], settle=0.3)
    res = r.finish()
    p = poses(r.log_path)
    assert any(e > t_clear for _, e in visits(p["b"], ZONE_ARCS[0]["b"]))
    assert not res.collisions
    assert any(e["what"] == "clear" for e in res.events)
    check_separation(r.log_path)
    # b is blocked by design while a lies dead inside zone 0, until the operator's clear.
    check_waiting(r.log_path, REQUEST_LEAD, exclude=(t_kill - 1.0, t_clear + SETTLE_SIM))


def test_lost_delayed_duplicated_messages(runner_factory) -> None:
    faults = {n: Faults(drop=0.2, duplicate=0.2, delay=0.05, seed=k)
              for k, n in enumerate("abc")}
    r = runner_factory(150.0, faults=faults)
    # Garbage on the protocol keys (bad JSON, another version, a wrong field type) is
    # validated away by every receiver.
    assert r.transport is not None
    for k, junk in enumerate((b"{not json", b'{"v": 2, "type": "request"}',
                              b'{"v": 1, "type": "grant", "from": "a", "inc": "x"}')):
        r.transport.session.put(f"{r.transport.ns}/zone/0/request/junk{k}", junk)
        r.transport.session.put(f"{r.transport.ns}/status/junk{k}", junk)
    res = r.finish()
    assert not res.collisions
    assert_mutual_exclusion(r.log_path)
    p = poses(r.log_path)
    for n in "abc":  # no deadlock: 150 s is 16 laps undisturbed
        assert laps_after(p[n], 0.0) > 8, (n, res.agents[n])
        assert res.agents[n] is not None
    assert sum(a["dropped"] for a in res.agents.values() if a) > 0
    assert sum(a["duplicates"] for a in res.agents.values() if a) > 0
    assert all(res.agents[n]["invalid"] >= 3 for n in "abc")
    for v in res.summary["min_separation"].values():
        assert v["distance"] > v["clearance"]
    check_separation(r.log_path)
    # A lost request or grant costs one retransmission period (0.1 wall s) plus the delay
    # (0.05 s): 2.25 simulated s at x15. A round trip fails with probability
    # 1 - 0.8² = 0.36 at 20 % drop; we allow 6 in a row per hand-over (0.36⁶ ≈ 0.2 %).
    # Measured worst lap: 10.7 s at rest against 6.3 s without the allowance.
    check_waiting(r.log_path, REQUEST_LEAD + 6 * (0.1 + 0.05))


def _restart(r: Runner, name: str) -> tuple[float, float]:
    """Kill and restart ``name``; its last reported (unwrapped) arc length and sim time."""
    assert r.monitor is not None
    r.kill(name)
    time.sleep(0.3)
    r.monitor.poll()
    tr = r.monitor.tracks[r.monitor.index[name]]
    last_s, last_t = tr.s[-1], tr.t[-1]
    r.spawn(name)
    return last_s, last_t


def _lives(samples: list[tuple[float, float, int]]) -> tuple[list, list]:
    incs = sorted({inc for _, _, inc in samples})
    assert len(incs) == 2
    return ([x for x in samples if x[2] == incs[0]], [x for x in samples if x[2] == incs[1]])


def test_restarted_agent_rejoins_where_it_stopped(runner_factory) -> None:
    duration = 160.0
    r = runner_factory(duration)
    assert r.wait(until=lambda m: m.sim_time() > 20 and at(
        "b", lambda st, s: st == "ahead" and 6.0 < s < 7.5)(m), timeout=40)
    last_s, _ = _restart(r, "b")
    res = r.finish()
    assert not res.collisions
    assert_mutual_exclusion(r.log_path)
    old, new = _lives(poses(r.log_path)["b"])
    # The new b re-localises where the old one stopped (the projection of its pose, within
    # the tracking margin of its reference), not at its scenario start (2.0 m): the unwrapped
    # arc length, so the lap count, goes on from there.
    assert new[0][1] == pytest.approx(last_s, abs=2 * 0.05)
    assert new[0][1] == pytest.approx(old[-1][1], abs=2 * 0.05)
    t_restart = new[0][0]
    assert any(s > t_restart for s, _ in visits(new, ZONE_ARCS[0]["b"]))
    assert any(s > t_restart for s, _ in visits(new, ZONE_ARCS[1]["b"]))
    # Progress from the run's own simulated time (a loaded machine slows the wall clock, not
    # this): at 1 m/s a lap is L = 9.41 s; at least half the undisturbed laps remain.
    p = poses(r.log_path)
    expect = 0.5 * (duration - t_restart) / L
    for samples in (new, p["a"], p["c"]):
        assert laps_after(samples, t_restart) > expect
    assert res.exit_codes["b"] == 0
    assert math.isfinite(res.summary["peak_field"])
    check_separation(r.log_path)
    check_waiting(r.log_path, REQUEST_LEAD, exclude=(old[-1][0] - 1.0, t_restart + SETTLE_SIM))


def test_restart_inside_a_zone_goes_on_from_inside(runner_factory) -> None:
    r = runner_factory(120.0)
    arc = ZONE_ARCS[0]["b"]
    assert r.wait(until=lambda m: m.sim_time() > 15 and at(
        "b", lambda st, s: st == "inside" and 0.3 < (s - arc[0]) % L < 1.2)(m), timeout=40)
    last_s, last_t = _restart(r, "b")
    res = r.finish()
    assert not res.collisions
    assert_mutual_exclusion(r.log_path)
    old, new = _lives(poses(r.log_path)["b"])
    assert inside(arc, old[-1][1])  # died inside...
    assert inside(arc, new[0][1])  # ...and came back inside
    assert new[0][1] == pytest.approx(last_s, abs=2 * 0.05)
    # It leaves the zone and laps on (progress from the run's own simulated time, as above:
    # a loaded machine delays the restart in wall time, so in simulated time too); a waited
    # for zone 0 while b was dead inside it.
    p = poses(r.log_path)
    assert any(t > new[0][0] for t, _ in visits(new, ZONE_ARCS[1]["b"]))
    assert laps_after(new, 0.0) > 0.5 * (120.0 - new[0][0]) / L
    assert not any(last_t < s < new[0][0] for s, _ in visits(p["a"], ZONE_ARCS[0]["a"]))
    for v in res.summary["min_separation"].values():
        assert v["distance"] > v["clearance"]
    check_separation(r.log_path)
    check_waiting(r.log_path, REQUEST_LEAD, exclude=(last_t - 1.0, new[0][0] + SETTLE_SIM))


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status", encoding="utf-8") as fh:
            return any(line.startswith("State:") and "Z" in line for line in fh)
    except FileNotFoundError:
        return True


def test_agents_do_not_outlive_a_crashed_runner(tmp_path: Path) -> None:
    # A runner process that dies without cleaning up (os._exit): its agents notice that
    # their parent is gone and stop by themselves.
    script = tmp_path / "crash.py"
    script.write_text(
        "import os, sys\n"
        "from persimon.runtime import Runner\n"
        f"r = Runner({str(SCENARIO)!r}, {str(SOLUTION)!r}, 10000.0, speedup=1.0,\n"
        f"           workdir={str(tmp_path / 'work')!r}).start()\n"
        "print(' '.join(str(p.pid) for p in r.procs.values()), flush=True)\n"
        "os._exit(1)\n", encoding="utf-8")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=60)
    pids = [int(p) for p in out.stdout.split()]
    assert len(pids) == 3, out.stderr
    deadline = time.time() + 15
    try:
        while time.time() < deadline and not all(_gone(p) for p in pids):
            time.sleep(0.1)
        assert all(_gone(p) for p in pids)
    finally:
        for p in pids:  # never leave them behind, even when the assertion fails
            if not _gone(p):
                os.killpg(p, signal.SIGKILL)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"drop": 2.0}, "drop"), ({"drop": 1.0}, "drop"), ({"drop": -0.1}, "drop"),
     ({"duplicate": 1.5}, "duplicate"), ({"delay": -1.0}, "delay"),
     ({"delay": math.inf}, "delay")],
)
def test_fault_probabilities_and_delay_are_checked(kwargs: dict[str, float], field: str) -> None:
    # `persimon run --drop 2` used to run with every message dropped, no error.
    from persimon.errors import InputError

    with pytest.raises(InputError, match=f"fault injection {field} must be"):
        Faults(**kwargs)
    assert Faults(drop=0.5, duplicate=1.0, delay=0.2).active


@pytest.mark.parametrize(("zone", "repeat", "what"), [(-1, 5, "--zone"), (0, 0, "--repeat")])
def test_clear_zone_checks_its_arguments_before_connecting(
    zone: int, repeat: int, what: str
) -> None:
    # zone -1 used to be a pydantic ValidationError traceback; --repeat 0 silently sent once.
    from persimon.errors import InputError

    with pytest.raises(InputError, match=f"clear-zone {what} must be"):
        clear_zone("s", zone, "a", ["tcp/127.0.0.1:1"], repeat=repeat)
