"""The agent's motion logic without a network: asking, braking to the stop point, waiting,
entering after the grant, leaving."""

from __future__ import annotations

import pytest

from persimon.avoidance import Zone, ZoneMember
from persimon.geometry import ClosedPath
from persimon.motion import SpeedProfile
from persimon.runtime import Agent, AgentConfig, GrantMessage, RequestMessage, ZoneProtocol


def make_agent() -> tuple[Agent, ZoneProtocol]:
    path = ClosedPath.circle([0.0, 0.0], 1.5, tolerance=0.002)
    zone = Zone(0, (ZoneMember("a", 3.0, 4.0, 2.5), ZoneMember("b", 1.0, 2.0, 0.5)))
    cfg = AgentConfig(deceleration=2.0, request_lead=0.1)
    a = Agent("a", path, SpeedProfile.constant(path.length, 1.0), [zone], cfg, start=0.0)
    b = ZoneProtocol("b", 5, {0: ("a", "b")})
    a.protocol.peer_alive("b", 5, True, 0.0)
    b.peer_alive("a", a.inc, True, 0.0)
    return a, b


def test_waits_at_the_stop_point_without_a_grant() -> None:
    a, _ = make_agent()
    top = 0.0
    for _ in range(600):  # 6 s: without the zone it would be 6 m along
        a.step(0.0)
        top = max(top, a.ref.s)
    # Asked once 0.35 m before the braking point (lead 0.1 s × 1 m/s + v²/2a = 0.25 m)...
    assert any(isinstance(m, RequestMessage) for m in a._outbox)
    # ...braked at 2 m/s² and came to rest exactly at the stop point, short of the entry.
    assert a.ref.mode == "halt"
    assert a.ref.s == pytest.approx(2.5, abs=1e-9)
    assert top == pytest.approx(2.5, abs=1e-9)
    assert a.tracker.xi == 0.0
    assert a.entered == 0
    assert a.leg is not None
    assert a.leg.stage == "wanting"


def test_enters_after_the_grant_and_releases_at_the_exit() -> None:
    a, b = make_agent()
    for _ in range(400):
        a.step(0.0)
    requests = [m for m in a._outbox if isinstance(m, RequestMessage)]
    [grant] = b.handle(requests[0], 4.0)
    assert isinstance(grant, GrantMessage)
    a.protocol.handle(grant, 4.0)
    a._outbox.clear()
    for _ in range(300):
        a.step(4.0)
    assert a.entered == 1
    # From rest at 2.5 m: 0.5 s at 2 m/s² to 1 m/s (0.25 m), then 1.25 m to the exit at 4 m:
    # out after 1.75 s of the 3 s stepped.
    assert a.protocol.state[0] == "outside"
    assert a.ref.s > 4.0
    assert any(m.type == "release" for m in a._outbox)
    assert a.max_error < 0.05


@pytest.mark.parametrize("duration", [0.0, -1.0, float("nan")])
def test_config_refuses_a_duration_that_is_not_positive(duration: float) -> None:
    # `persimon agent --duration -1` used to exit 0 at once, having run nothing.
    from persimon.errors import InputError

    with pytest.raises(InputError, match="duration must be > 0 s or inf"):
        AgentConfig(duration=duration)
    assert AgentConfig(duration=float("inf")).duration == float("inf")


def test_started_inside_a_zone_holds_it_before_any_message() -> None:
    # a (re)starts at 3.5 m, inside its zone [3, 4]: it holds the zone at once, so b's
    # request (however early its timestamp) is deferred, not granted.
    path = ClosedPath.circle([0.0, 0.0], 1.5, tolerance=0.002)
    zone = Zone(0, (ZoneMember("a", 3.0, 4.0, 2.5), ZoneMember("b", 1.0, 2.0, 0.5)))
    a = Agent("a", path, SpeedProfile.constant(path.length, 1.0), [zone], AgentConfig(),
              start=3.5, at_rest=True)
    b = ZoneProtocol("b", 5, {0: ("a", "b")})
    a.protocol.peer_alive("b", 5, True, 0.0)
    assert a.protocol.state[0] == "inside"
    [request, _status] = b.want(0, 0.0)
    assert not [m for m in a.protocol.handle(request, 0.0) if isinstance(m, GrantMessage)]
    for _ in range(200):   # 2 s: from rest out of the zone (0.5 m), then the grant goes out
        a.step(0.0)
    assert a.protocol.state[0] == "outside"
    assert any(isinstance(m, GrantMessage) and m.to == "b" for m in a._outbox)


def test_started_moving_past_the_braking_point_holds_the_zone_and_drives_through() -> None:
    # a starts 0.3 m before its stop point (2.5) at 1 m/s with a 2 m/s² braking limit: its
    # braking distance 1²/(2·2) = 0.25 m... at 2.3 m it is 0.2 m away (< 0.25): it cannot
    # rest at the stop point, so it holds the zone at once instead of halting (a speed jump
    # from 1 m/s to 0, 0.09 m of tracking error before this fix, on a user's warehouse).
    path = ClosedPath.circle([0.0, 0.0], 1.5, tolerance=0.002)
    zone = Zone(0, (ZoneMember("a", 3.0, 4.0, 2.5), ZoneMember("b", 1.0, 2.0, 0.5)))
    cfg = AgentConfig(deceleration=2.0, request_lead=0.1)
    a = Agent("a", path, SpeedProfile.constant(path.length, 1.0), [zone], cfg, start=2.3)
    assert a.leg is not None
    assert a.leg.stage == "committed"
    slowest = 1.0
    for _ in range(300):  # 3 s: through the zone (entry 0.7 m, exit 1.7 m ahead)
        a.step(0.0)
        slowest = min(slowest, a.ref.sdot)
    assert slowest == pytest.approx(1.0)
    assert a.entered == 1
    assert a.max_error < cfg.tracking_margin
    # 0.05 m before the braking point (2.25) it brakes and waits as usual.
    b = Agent("a", path, SpeedProfile.constant(path.length, 1.0), [zone], cfg, start=2.2)
    assert b.leg is None
