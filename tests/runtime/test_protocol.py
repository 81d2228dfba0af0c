"""The zone protocol as a pure state machine: safety under loss, duplication, reordering,
deaths and restarts; liveness once messages get through."""

from __future__ import annotations

import random

import pytest

from persimon.runtime import (
    ClearMessage,
    GrantMessage,
    ReleaseMessage,
    RequestMessage,
    ZoneProtocol,
    encode,
    parse_message,
)

ZONES = {0: ("a", "b", "c"), 1: ("a", "b")}


def team(names=("a", "b", "c"), zones=ZONES, **kw):
    ps = {n: ZoneProtocol(n, 100 + i, zones, **kw) for i, n in enumerate(names)}
    for p in ps.values():
        for q in ps.values():
            if q.me != p.me and q.me in p.peers:
                p.peer_alive(q.me, q.inc, True, 0.0)
    return ps


def deliver(ps, msgs, now, exclude=()):
    """Deliver every message to every other protocol until quiet (a perfect network)."""
    queue = list(msgs)
    while queue:
        m = queue.pop(0)
        for p in ps.values():
            if p.me != m.sender and p.me not in exclude:
                queue += p.handle(m, now)


def test_single_request_is_granted_by_all_members() -> None:
    ps = team()
    deliver(ps, ps["a"].want(0, 0.0), 0.0)
    assert ps["a"].may_enter(0, 0.0)


def test_simultaneous_requests_only_the_older_enters() -> None:
    ps = team()
    ra, rb = ps["a"].want(0, 0.0), ps["b"].want(0, 0.0)
    # Both requests carry Lamport time 1; the tie is broken by name: a before b.
    deliver(ps, ra + rb, 0.0)
    assert ps["a"].may_enter(0, 0.0)
    assert not ps["b"].may_enter(0, 0.0)
    deliver(ps, ps["a"].commit(0), 0.0)
    deliver(ps, ps["a"].leave(0, 0.1), 0.1)
    assert ps["b"].may_enter(0, 0.1)


def test_grants_carry_the_scenario_time_they_hold_from() -> None:
    # a holds zone 1 (members a, b); b's request is deferred; a leaves at scenario time 7.25
    # (its exit, placed inside the step by the agent): the deferred grant holds from 7.25.
    ps = team(names=("a", "b"), zones={1: ("a", "b")})
    deliver(ps, ps["a"].want(1, 0.0), 0.0)
    deliver(ps, ps["a"].commit(1), 0.0)
    deliver(ps, ps["b"].want(1, 0.0), 0.0)
    assert not ps["b"].may_enter(1, 0.0)
    deliver(ps, ps["a"].leave(1, 0.5, at=7.25), 0.5)
    assert ps["b"].may_enter(1, 0.5)
    assert ps["b"].grant_time(1, 0.5) == 7.25
    # A retransmitted request is granted again at once, with the time since which a has been
    # outside: 7.25 again (the same promise), however late it is answered.
    [request] = [m for m in ps["b"].tick(0.7) if isinstance(m, RequestMessage)]
    [grant] = ps["a"].handle(request, 0.7)
    assert isinstance(grant, GrantMessage)
    assert grant.at == 7.25
    ps["b"].handle(grant, 0.7)
    assert ps["b"].grant_time(1, 0.7) == 7.25
    assert parse_message(encode(grant)) == grant


def test_grant_time_is_the_latest_stamp_of_the_required_grants() -> None:
    # c has been outside zone 0 since 2.0, b since 5.5 (its last exit): a may enter from 5.5
    # on in scenario time. A grant without a stamp (an older peer) gives None; copies keep
    # the earliest stamp of the same request.
    ps = team()
    ps["b"].outside_since[0], ps["c"].outside_since[0] = 5.5, 2.0
    deliver(ps, ps["a"].want(0, 0.0), 0.0)
    assert ps["a"].grant_time(0, 0.0) == 5.5
    g = ps["b"]._grant(0, "a", ps["a"].inc, ps["a"].request[0][0])
    later = g.model_copy(update={"at": 6.0, "msg_id": "b:101:99"})
    ps["a"].handle(later, 0.1)
    assert ps["a"].grant_time(0, 0.1) == 5.5
    old = ps["a"].grants[0]["b"]
    ps["a"].grants[0]["b"] = (*old[:3], None)
    assert ps["a"].grant_time(0, 0.1) is None


def test_request_after_a_grant_has_lower_priority() -> None:
    ps = team()
    deliver(ps, ps["a"].want(0, 0.0), 0.0)  # b and c granted a
    deliver(ps, ps["b"].want(0, 0.0), 0.0)  # b's clock is past a's request: a keeps priority
    assert ps["a"].may_enter(0, 0.0)
    assert not ps["b"].may_enter(0, 0.0)


def test_grants_are_leases() -> None:
    ps = team(lease_s=1.0)
    deliver(ps, ps["a"].want(0, 0.0), 0.0)
    assert ps["a"].may_enter(0, 0.9)
    assert not ps["a"].may_enter(0, 1.01)
    deliver(ps, ps["a"].tick(1.01), 1.01)  # the retransmitted request renews the leases
    assert ps["a"].may_enter(0, 1.02)


def test_dead_outside_does_not_block_but_dead_inside_does() -> None:
    ps = team(settle_s=0.5)
    deliver(ps, ps["c"].tick(0.0) + ps["b"].tick(0.0), 0.0)  # status: both outside
    # c dies outside every zone, b dies inside zone 1 (its in-zone token vanishes with it).
    deliver(ps, ps["b"].want(1, 0.0), 0.0, exclude=("c",))
    deliver(ps, ps["b"].commit(1), 0.0)
    ps["a"].inzone_token(1, "b", ps["b"].inc, True, 0.0, visit=1)
    ps["a"].peer_alive("c", ps["c"].inc, False, 1.0)
    ps["a"].peer_alive("b", ps["b"].inc, False, 1.0)
    ps["a"].inzone_token(1, "b", ps["b"].inc, False, 1.0, visit=1)
    assert ps["a"].required(0, 1.2) == {"b", "c"}  # still settling
    # c is excused everywhere; b only where it died outside (zone 0): zones are merged
    # whenever they touch, so a robot inside zone 1 cannot be in zone 0's conflict region.
    assert ps["a"].required(0, 1.6) == set()
    assert ps["a"].blocking(1, 1.6) == ["b"]
    # An operator clears b from zone 1: a may ask for it without b.
    ps["a"].handle(ClearMessage(sender="operator", inc=0, msg_id="op:1", ts=0, zone=1,
                                robot="b"), 2.0)
    assert ps["a"].required(1, 2.0) == set()


def test_dead_just_after_leaving_does_not_block() -> None:
    # b leaves zone 1 and dies a moment later: its token vanished at its exit, and its status
    # after the exit says outside with one commit counted: it no longer blocks zone 1.
    ps = team(names=("a", "b"), zones={1: ("a", "b")}, settle_s=0.5)
    deliver(ps, ps["b"].want(1, 0.0), 0.0)
    deliver(ps, ps["b"].commit(1), 0.0)
    ps["a"].inzone_token(1, "b", ps["b"].inc, True, 0.0, visit=1)
    ps["a"].inzone_token(1, "b", ps["b"].inc, False, 1.0, visit=1)
    deliver(ps, ps["b"].leave(1, 1.0), 1.0)
    ps["a"].peer_alive("b", ps["b"].inc, False, 1.05)
    assert ps["a"].required(1, 1.6) == set()


def test_dead_with_a_lost_exit_status_blocks() -> None:
    # The same, but b's statuses after its exit were lost: a only knows that b committed
    # (status "committed", 1 entry) and that its token vanished: b may have died inside.
    ps = team(names=("a", "b"), zones={1: ("a", "b")}, settle_s=0.5)
    deliver(ps, ps["b"].want(1, 0.0), 0.0)
    deliver(ps, ps["b"].commit(1), 0.0)
    ps["a"].inzone_token(1, "b", ps["b"].inc, True, 0.0, visit=1)
    ps["a"].inzone_token(1, "b", ps["b"].inc, False, 1.0, visit=1)
    ps["b"].leave(1, 1.0)  # never delivered
    ps["a"].peer_alive("b", ps["b"].inc, False, 1.05)
    assert ps["a"].required(1, 5.0) == {"b"}


def test_unknown_dead_peer_blocks() -> None:
    ps = team()
    ps["a"].peer_alive("c", ps["c"].inc, False, 1.0)  # died before any status was heard
    assert "c" in ps["a"].required(0, 5.0)


def test_restart_voids_grants_of_the_previous_incarnation() -> None:
    ps = team(names=("a", "b"), zones={0: ("a", "b")})
    deliver(ps, ps["a"].want(0, 0.0), 0.0)
    assert ps["a"].may_enter(0, 0.0)
    b2 = ZoneProtocol("b", ps["b"].inc + 1, {0: ("a", "b")})
    ps["a"].peer_alive("b", b2.inc, True, 0.1)  # restarted b appears
    assert not ps["a"].may_enter(0, 0.1)
    # A delayed grant from the old incarnation is ignored.
    old = GrantMessage(sender="b", inc=ps["b"].inc, msg_id="b:old:9", ts=50, zone=0, to="a",
                       to_inc=ps["a"].inc, req=1, lease_s=1.0)
    ps["a"].handle(old, 0.2)
    assert not ps["a"].may_enter(0, 0.2)
    b2.peer_alive("a", ps["a"].inc, True, 0.2)
    for m in ps["a"].tick(0.3):
        for reply in b2.handle(m, 0.3):
            ps["a"].handle(reply, 0.3)
    assert ps["a"].may_enter(0, 0.3)


def test_messages_round_trip_and_invalid_ones_are_dropped() -> None:
    m = RequestMessage(sender="a", inc=1, msg_id="a:1:1", ts=4, zone=2, req=1, req_ts=4)
    assert parse_message(encode(m)) == m
    assert b'"from":"a"' in encode(m)
    assert parse_message(encode(m).replace(b'"v":1', b'"v":7')) is None
    assert parse_message(b'{"v": 1, "type": "grant", "from": "a"}') is None
    assert parse_message(b"\xff\xfe") is None
    rel = ReleaseMessage(sender="a", inc=1, msg_id="a:1:2", ts=5, zone=0)
    assert parse_message(encode(rel).decode()) == rel


@pytest.mark.parametrize("seed", range(12))
def test_random_faulty_network_is_safe_and_live(seed: int) -> None:
    """Three robots cycling through two zones over a network that drops 30 %, duplicates 20 %
    and delays/reorders messages: never two robots committed/inside one zone; every robot
    keeps completing cycles."""
    rng = random.Random(seed)
    ps = team(lease_s=1.0, retry_s=0.1)
    plans = {"a": [0, 1], "b": [1, 0], "c": [0]}
    step = dict.fromkeys(ps, 0)
    phase = dict.fromkeys(ps, ("idle", 0.0))
    done = dict.fromkeys(ps, 0)
    in_flight: list[tuple[float, object]] = []
    dt, now = 0.02, 0.0

    def send(msgs):
        for m in msgs:
            if rng.random() < 0.3:
                continue
            for _ in range(2 if rng.random() < 0.2 else 1):
                in_flight.append((now + rng.uniform(0.0, 0.3), m))

    for _ in range(3000):
        now += dt
        due = [m for t, m in in_flight if t <= now]
        in_flight[:] = [(t, m) for t, m in in_flight if t > now]
        rng.shuffle(due)
        for m in due:
            for p in ps.values():
                if p.me != m.sender:
                    send(p.handle(m, now))
        for n, p in ps.items():
            z = plans[n][step[n] % len(plans[n])]
            st, since = phase[n]
            if st == "idle" and now - since > rng.uniform(0.0, 0.2):
                send(p.want(z, now))
                phase[n] = ("wanting", now)
            elif st == "wanting" and p.may_enter(z, now):
                send(p.commit(z))
                phase[n] = ("inside", now)
            elif st == "inside" and now - since > 0.15:
                send(p.leave(z, now))
                phase[n] = ("idle", now)
                step[n] += 1
                done[n] += 1
            send(p.tick(now))
        for z, members in ZONES.items():
            holders = [n for n in members if ps[n].state[z] in ("committed", "inside")]
            assert len(holders) <= 1, (now, z, holders)
    assert min(done.values()) >= 5, done
