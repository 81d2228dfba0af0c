"""The compiled per-point scan (numba) against the numpy padded-matrix scan, and event counts."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.geometry import ClosedPath, disk_coverage
from persimon.motion import SpeedProfile, Trajectory
from persimon.sim import _events, simulate_arrays
from persimon.sim._events import DepositSource, integrate
from persimon.sim._scan import HAVE_NUMBA

from ._cases import arcs

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba (persimon[fast]) not installed")


def _field(n: int, seed: int, stops: bool):  # type: ignore[no-untyped-def]
    """Three robots on two circles and a bow tie, random profiles, points near the paths."""
    rng = np.random.default_rng(seed)
    paths = [
        ClosedPath.circle([0.0, 0.0], 5.0, tolerance=1e-3),
        ClosedPath.circle([4.0, 0.0], 4.0, tolerance=1e-3),
        ClosedPath.polyline([[-3.0, -3.5], [7.0, 3.5], [7.0, -3.5], [-3.0, 3.5]]),
    ]
    owner = rng.integers(0, 3, n)
    xy = np.empty((n, 2))
    for r, p in enumerate(paths):
        k = owner == r
        xy[k] = p.point_at(rng.uniform(0, p.length, int(k.sum())))
    xy += rng.normal(0, 0.5, (n, 2))
    cov = [disk_coverage(p, 1.0, xy) for p in paths]
    profiles = [
        SpeedProfile(np.linspace(0, p.length, 9), rng.uniform(0.5, 1.5, 8)) for p in paths
    ]
    duration = 6 * max(pr.period for pr in profiles)
    trs = []
    for pr, p in zip(profiles, paths, strict=True):
        tr = Trajectory.from_profile(pr, float(rng.uniform(0, p.length)), duration + 50.0)
        if stops:  # stops inside arcs keep points covered; the run must see them
            tr = tr.with_stops([(float(rng.uniform(0, 3 * p.length)), 7.0)])
        trs.append(tr)
    cons = rng.uniform(0.05, 0.3, (3, n))
    prod = rng.uniform(0.005, 0.02, n)
    return cov, cons, prod, trs, duration


def _both(*args, **kw):  # type: ignore[no-untyped-def]
    return integrate(*args, backend="numba", **kw), integrate(*args, backend="numpy", **kw)


@pytest.mark.parametrize(("seed", "stops", "random"), [(0, False, False), (1, True, False),
                                                       (2, False, True), (3, True, True)])
def test_compiled_scan_equals_the_matrix_scan(seed: int, stops: bool, random: bool) -> None:
    cov, cons, prod, trs, duration = _field(1500, seed, stops)
    times = np.linspace(0.0, duration, 300)
    snaps = np.array([0, 7, 150, 299])
    z0 = np.random.default_rng(seed).uniform(0, 0.5, prod.size)
    dep = (lambda: DepositSource(prod, 20.0, seed)) if random else (lambda: None)
    p_det = np.zeros(prod.size) if random else prod
    a, b = (
        integrate(cov, cons, p_det, trs, 0.0, duration, z0, times, deposits=dep(),
                  snapshot_index=snaps, track_zero=True, backend=be)
        for be in ("numba", "numpy")
    )
    scale = float(b.peak.max())
    for name in ("final", "peak", "sample_max", "snapshots", "trough"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-12 * scale,
                                   err_msg=name)
    # First empty time: the same wherever the field empties (inf where it never does).
    np.testing.assert_array_equal(np.isfinite(a.first_zero), np.isfinite(b.first_zero))
    fin = np.isfinite(b.first_zero)
    np.testing.assert_allclose(a.first_zero[fin], b.first_zero[fin], rtol=1e-12, atol=1e-9)
    assert a.n_coverage_events == b.n_coverage_events > 0
    assert a.n_deposits == b.n_deposits


def test_peak_times_of_the_compiled_scan_hold_the_peak() -> None:
    # Steady fields repeat their peak value lap after lap, so the first time it is reached
    # can differ between two roundings; either way the field AT that time must be the peak.
    # Oracle: the numpy scan's snapshots at the compiled scan's peak times.
    cov, cons, prod, trs, duration = _field(400, 5, False)
    times = np.linspace(0.0, duration, 200)
    a = integrate(cov, cons, prod, trs, 0.0, duration, np.zeros(prod.size), times,
                  backend="numba")
    pick = np.argsort(-a.peak)[:30]
    at = np.union1d(times, a.peak_time[pick])
    b = integrate(cov, cons, prod, trs, 0.0, duration, np.zeros(prod.size), at,
                  snapshot_index=np.searchsorted(at, a.peak_time[pick]), backend="numpy")
    assert b.snapshots is not None
    got = b.snapshots[np.arange(pick.size), pick]
    np.testing.assert_allclose(got, a.peak[pick], rtol=1e-12)


@pytest.mark.parametrize("chunk", [None, 1e9])
def test_many_laps_in_one_chunk_and_full_lap_arcs(chunk: float | None) -> None:
    # One chunk over the whole run (every lap's events of a point in one buffer, arriving
    # lap after lap per arc, not in time order) and arcs of exactly one lap (covered all
    # the time: no event at all) must give the numpy scan's field.
    cov, cons, prod, trs, duration = _field(500, 11, True)
    times = np.linspace(0.0, duration, 50)
    a, b = (integrate(cov, cons, prod, trs, 0.0, duration, np.zeros(prod.size), times,
                      chunk_duration=chunk, backend=be) for be in ("numba", "numpy"))
    scale = float(b.peak.max())
    for name in ("final", "peak", "sample_max"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0,
                                   atol=1e-12 * scale, err_msg=name)
    assert a.n_coverage_events == b.n_coverage_events
    # Arc [0, 10] on L = 10 (the whole loop), v = 1, 30 s: point 0 always covered, field
    # 5 − (c − p)·t = 5 − t, empty at 5 s. Point 1 (arc [2, 3]): +1/s, −1/s on [2, 3] of
    # each lap: +2 − 1 + 7 = +8 per lap, 24 at 30 s (the peak).
    whole = arcs(10.0, [[(0.0, 10.0)], [(2.0, 3.0)]])
    tr = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), 0.0, 30.0)
    for be in ("numba", "numpy"):
        out = integrate([whole], np.array([[2.0, 2.0]]), np.array([1.0, 1.0]), [tr], 0.0,
                        30.0, np.array([5.0, 0.0]), np.linspace(0, 30, 7),
                        chunk_duration=chunk, backend=be)
        assert out.final[0] == 0.0
        assert out.peak[0] == 5.0
        assert out.final[1] == pytest.approx(24.0)
        assert out.peak[1] == pytest.approx(24.0)
        # Events as coverage_intervals defines them: point 1 enters at 2, 12, 22 and leaves
        # at 3, 13, 23 (6); point 0's lap intervals [0, 10], [10, 20], [20, 30] meet at the
        # lap boundaries: exits at 10, 20 and entries at 10, 20 (4); t = 0 and 30 are clipping.
        assert out.n_coverage_events == 10


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_ends_clipped_at_the_start_and_end_are_not_events(backend: str) -> None:
    # Arc [9, 11] on L = 10, start at s = 9.5 (inside the arc), v = 1 m/s, 20 s: covered on
    # [0, 1.5], [9.5, 11.5], [19.5, 20]. Footprint events: exit 1.5, entry 9.5, exit 11.5,
    # entry 19.5 = 4; the "entry" at t = 0 and "exit" at t = 20 are the run's clipping.
    a = arcs(10.0, [[(9.0, 11.0)]])
    tr = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), 9.5, 20.0)
    out = integrate([a], np.array([[2.0]]), np.array([0.5]), [tr], 0.0, 20.0, np.zeros(1),
                    np.linspace(0, 20, 5), backend=backend)
    assert out.n_coverage_events == 4
    # The field: +0.5/s outside, −1.5/s inside; empty at 1.5; 8 s up to 4 at 9.5; down to 1 at
    # 11.5; up 8 s to 5 at 19.5, then −1.5·0.5 → 4.25 at 20.
    assert out.final[0] == pytest.approx(4.25)
    assert out.peak[0] == pytest.approx(5.0)


def test_simulate_uses_the_compiled_scan_on_large_runs_and_agrees(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    cov, cons, prod, trs, duration = _field(3000, 9, False)
    # Lower the default switch-over so that this (small) run takes the compiled path.
    monkeypatch.setattr(_events, "_NUMBA_MIN_EVENTS", 50_000)
    r = simulate_arrays(cov, cons, prod, trs, duration)
    assert r.n_coverage_events >= 50_000
    b = integrate(cov, cons, prod, list(r.trajectories), r.t_start, r.t_start + duration,
                  np.zeros(prod.size), r.times, backend="numpy")
    np.testing.assert_allclose(r.peak_per_point, b.peak, atol=1e-12 * r.peak_field)
    np.testing.assert_allclose(r.max_field, b.sample_max, atol=1e-12 * r.peak_field)


def test_threads_give_the_same_field_bit_for_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    from persimon.sim import _scan

    cov, cons, prod, trs, duration = _field(2000, 13, True)
    times = np.linspace(0.0, duration, 120)
    snaps = np.array([3, 60])

    def run() -> _events.Outcome:
        return integrate(cov, cons, prod, trs, 0.0, duration, np.zeros(prod.size), times,
                         snapshot_index=snaps, track_zero=True, backend="numba")

    monkeypatch.setattr(_scan, "MAX_THREADS", 1)
    one = run()
    monkeypatch.setattr(_scan, "MAX_THREADS", 2)
    monkeypatch.setattr(_scan, "THREAD_MIN_POINTS", 100)
    monkeypatch.setattr(_scan.os, "cpu_count", lambda: 2)
    two = run()
    for name in ("final", "peak", "peak_time", "sample_max", "snapshots", "trough",
                 "first_zero"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)
    assert one.n_coverage_events == two.n_coverage_events
