"""The monitor's bookkeeping over a real Zenoh link: pose batches and tokens in, log records and
the live table out."""

from __future__ import annotations

import io
import json
import time
from pathlib import Path

import pytest
from rich.console import Console

from persimon.runtime import Monitor, PoseMessage, Transport, free_base_port, runtime_zones
from persimon.scenario import load_scenario

CHAIN = Path(__file__).parent / "data" / "chain.yaml"


@pytest.mark.network
@pytest.mark.timeout(30)
def test_monitor_records_poses_events_and_separations() -> None:
    sc = load_scenario(CHAIN)
    zones = runtime_zones(sc)
    t = [0.1 * k for k in range(1, 21)]

    def pose(name: str, x: float) -> PoseMessage:
        return PoseMessage(sender=name, inc=7, msg_id=f"{name}:7:1", ts=1, t=t, x=[x] * 20,
                           y=[0.0] * 20, theta=[0.0] * 20, s=[0.0] * 20, err=[0.01] * 20,
                           state="wanting", zone=0, laps=0, waiting_for=["b"])

    port = free_base_port(2)
    ep = [f"tcp/127.0.0.1:{port}"], [f"tcp/127.0.0.1:{port + 1}"]
    mon = Transport("t-monitor", "monitor", ep[0], ep[1], poses=True)
    robot = Transport("t-monitor", "a", ep[1], ep[0])
    try:
        log = io.StringIO()
        # Epoch far ahead: poll() never integrates; the test does, once every pose is in.
        m = Monitor(sc, zones, mon, log=log, speedup=1.0, epoch=time.time() + 1e6,
                    duration=2.0)
        robot.declare("alive", "alive/a/7")
        robot.declare("inzone", "inzone/0/b/7/1")
        deadline = time.time() + 10
        while time.time() < deadline and not (m.alive["a"] and all(tr.t for tr in m.tracks)):
            for name, x in (("a", 0.0), ("b", 0.3), ("c", 9.0)):
                if not m.tracks[m.index[name]].t:
                    robot.send(pose(name, x), faulty=False)
            time.sleep(0.05)
            m.poll()
        m.advance(2.0)
    finally:
        robot.close()
        mon.close()
    s = m.summary()
    # a at x = 0 and b at x = 0.3: 0.3 m apart, closer than 0.15 + 0.15 + 0.1 = 0.4 m.
    assert s["collisions"] == ["a-b"]
    assert abs(s["min_separation"]["a-b"]["distance"] - 0.3) < 1e-12
    assert m.occupancy[0] == {"b"}
    records = [json.loads(line) for line in log.getvalue().splitlines()]
    assert [r["type"] for r in records[:2]] == ["header", "start"]
    assert {r["type"] for r in records} >= {"pose", "event", "field"}
    console = Console(file=io.StringIO(), width=160)
    console.print(m.table())
    text = console.file.getvalue()
    assert "wanting" in text
    assert "a-b 0.30/0.40 m" in text
