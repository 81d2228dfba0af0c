"""Invariants of the exact simulator (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from persimon.motion import SpeedProfile, Trajectory
from persimon.sim import simulate_arrays

from ._cases import arcs

L = 10.0


@st.composite
def worlds(draw: st.DrawFn) -> dict:
    n = draw(st.integers(1, 6))
    per_point = []
    for _ in range(n):
        m = draw(st.integers(0, 3))
        cuts = sorted(draw(st.lists(st.floats(0.0, 19.9), min_size=2 * m, max_size=2 * m,
                                    unique=True)))
        pieces = [(cuts[2 * k], cuts[2 * k + 1]) for k in range(m)]
        # keep arcs on [0, 2L) as disjoint sorted pieces of one lap with start < L
        ok = [(a, b) for a, b in pieces if a < L and b - a <= L]
        if ok and ok[-1][1] > L and ok[-1][1] - L >= ok[0][0]:
            ok = ok[:-1]
        per_point.append(ok)
    J = draw(st.integers(1, 4))
    speeds = draw(st.lists(st.floats(0.2, 3.0), min_size=J, max_size=J))
    prof = SpeedProfile(np.linspace(0.0, L, J + 1), speeds)
    dur = draw(st.floats(1.0, 80.0))
    start = draw(st.floats(0.0, L - 1e-6))
    stops = draw(st.lists(st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 5.0)), max_size=3))
    tr = Trajectory.from_profile(prof, start, dur + 20.0)
    tr = tr.with_stops([(tr.t0 + f * dur, d) for f, d in stops], at="t")
    c = draw(st.lists(st.floats(0.0, 5.0), min_size=n, max_size=n))
    p = draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n))
    z0 = draw(st.lists(st.floats(0.0, 10.0), min_size=n, max_size=n))
    return {"arcs": [arcs(L, per_point)], "c": [c], "p": p, "tr": tr, "dur": dur, "z0": z0}


def _run(w: dict, tr: Trajectory, dur: float, z0, **kw):  # type: ignore[no-untyped-def]
    kw.setdefault("samples", 20)
    return simulate_arrays(w["arcs"], w["c"], w["p"], [tr], dur, initial_field=z0, **kw)


@settings(max_examples=60, deadline=None)
@given(w=worlds(), rnd=st.none() | st.floats(0.5, 20.0), seed=st.integers(0, 2**31))
def test_field_is_never_negative(w: dict, rnd: float | None, seed: int) -> None:
    snaps = np.linspace(0, w["dur"], 17)
    r = _run(w, w["tr"], w["dur"], w["z0"], random_production=rnd, seed=seed,
             snapshot_times=snaps, samples=50)
    assert np.all(r.final_field >= 0)
    assert np.all(r.max_field >= 0)
    assert np.all(r.snapshots >= 0)
    assert np.all(r.peak_per_point >= r.final_field)
    assert np.all(r.peak_per_point >= np.asarray(w["z0"]))


@settings(max_examples=30, deadline=None)
@given(w=worlds(), rnd=st.floats(0.5, 20.0), seed=st.integers(0, 2**31))
def test_same_seed_same_run(w: dict, rnd: float, seed: int) -> None:
    a = _run(w, w["tr"], w["dur"], w["z0"], random_production=rnd, seed=seed)
    b = _run(w, w["tr"], w["dur"], w["z0"], random_production=rnd, seed=seed)
    assert a.final_field.tolist() == b.final_field.tolist()
    assert a.max_field.tolist() == b.max_field.tolist()
    assert a.n_deposits == b.n_deposits


@settings(max_examples=60, deadline=None)
@given(w=worlds(), frac=st.floats(0.05, 0.95), rnd=st.none() | st.floats(0.5, 20.0),
       seed=st.integers(0, 2**31))
def test_splitting_a_run_in_two_gives_the_same_result(
    w: dict, frac: float, rnd: float | None, seed: int
) -> None:
    tr, dur = w["tr"], w["dur"]
    cut = tr.t0 + frac * dur
    whole = _run(w, tr, dur, w["z0"], random_production=rnd, seed=seed,
                 snapshot_times=[cut])
    first, second = tr.split_at(cut)
    one = _run(w, first, cut - tr.t0, w["z0"], random_production=rnd, seed=seed)
    two = _run(w, second, tr.t0 + dur - cut, one.final_field, random_production=rnd,
               seed=seed)
    scale = 1.0 + np.max(np.abs(whole.peak_per_point))
    np.testing.assert_allclose(one.final_field, whole.snapshots[0], atol=1e-9 * scale)
    np.testing.assert_allclose(two.final_field, whole.final_field, atol=1e-9 * scale)
    np.testing.assert_allclose(np.maximum(one.peak_per_point, two.peak_per_point),
                               whole.peak_per_point, atol=1e-9 * scale)
    if rnd is not None:
        assert one.n_deposits + two.n_deposits == whole.n_deposits
