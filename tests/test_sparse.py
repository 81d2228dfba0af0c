"""persimon._sparse against scipy.sparse: every operation, bit for bit.

The oracle is scipy.sparse itself (what the LP builders used before): the default solve hands
HiGHS the same matrices as before to the last bit, so its answers do not move.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps
from hypothesis import given, settings
from hypothesis import strategies as st

from persimon._sparse import Csr, hstack, vstack


def _triplets(seed: int, n: int, m: int, k: int, *, pairs_only: bool = True):
    """Random triplets with duplicates (at most two of an entry when ``pairs_only``: the sum of
    three or more depends on the order scipy's unstable sort leaves them in)."""
    rng = np.random.default_rng(seed)
    r = rng.integers(0, n, k)
    c = rng.integers(0, m, k)
    if pairs_only:
        key = r * m + c
        _, first, counts = np.unique(key, return_index=True, return_counts=True)
        keep = np.zeros(k, dtype=bool)
        for f, cnt in zip(first, counts, strict=True):
            keep[np.flatnonzero(key == key[f])[: min(cnt, 2)]] = True
        r, c = r[keep], c[keep]
    v = rng.standard_normal(r.size) * 10.0 ** rng.integers(-8, 8, r.size)
    return r, c, v


def _same(ours: Csr, ref: sps.csr_array) -> None:
    ref = sps.csr_array(ref)
    ref.sum_duplicates()
    assert ours.shape == ref.shape
    np.testing.assert_array_equal(ours.indptr, ref.indptr)
    np.testing.assert_array_equal(ours.indices, ref.indices)
    np.testing.assert_array_equal(ours.data, ref.data)  # exact, not close


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 30), m=st.integers(1, 30),
       k=st.integers(0, 200))
def test_from_coo_matvec_rows_match_scipy(seed: int, n: int, m: int, k: int) -> None:
    r, c, v = _triplets(seed, n, m, k)
    ours = Csr.from_coo(r, c, v, (n, m))
    ref = sps.csr_array((v, (r, c)), shape=(n, m))
    _same(ours, ref)
    rng = np.random.default_rng(seed + 1)
    x = rng.standard_normal(m)
    np.testing.assert_array_equal(ours @ x, ref @ x)
    w = rng.standard_normal((m, 2))
    np.testing.assert_array_equal(ours @ w, ref @ w)
    idx = rng.integers(0, n, 2 * n)
    _same(ours.take_rows(idx), ref[idx])
    a, b = sorted(rng.integers(0, n + 1, 2))
    _same(ours.row_slice(int(a), int(b)), ref[a:b])
    cs = rng.standard_normal(n)
    _same(ours.scale_rows(cs), sps.csr_array(sps.diags_array(cs) @ ref))
    _same(ours.divided(0.3), ref / 0.3)
    np.testing.assert_array_equal(ours.toarray(), ref.toarray())
    start, index, value = ours.csc()
    csc = sps.csc_array(ref)
    np.testing.assert_array_equal(start, csc.indptr)
    np.testing.assert_array_equal(index, csc.indices)
    np.testing.assert_array_equal(value, csc.data)
    _same(Csr.of(ref), ref)
    _same(Csr.of(ours.to_scipy()), ref)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 20), widths=st.lists(
    st.integers(0, 12), min_size=1, max_size=4))
def test_stacks_match_scipy(seed: int, n: int, widths: list[int]) -> None:
    blocks, refs = [], []
    for i, w in enumerate(widths):
        r, c, v = _triplets(seed + i, n, max(w, 1), 3 * n)
        if w == 0:
            r, c, v = r[:0], c[:0], v[:0]
        blocks.append(Csr.from_coo(r, c, v, (n, w)))
        refs.append(sps.csr_array((v, (r, c)), shape=(n, w)))
    _same(hstack(blocks), sps.hstack(refs, format="csr"))
    tall = [b.take_rows(np.arange(b.shape[0])) for b in blocks if b.shape[1] == widths[0]]
    tall_ref = [x for x, w in zip(refs, widths, strict=True) if w == widths[0]]
    _same(vstack(tall), sps.vstack(tall_ref, format="csr"))


def test_duplicates_sum_in_the_order_given() -> None:
    # 1e16 + 1 − 1e16: left to right gives 0 (1e16 + 1 rounds to 1e16); any other order 1.
    A = Csr.from_coo([0, 0, 0], [1, 1, 1], [1e16, 1.0, -1e16], (1, 2))
    assert A.data.tolist() == [0.0]
    B = Csr.from_coo([0, 0, 0], [1, 1, 1], [1.0, 1e16, -1e16], (1, 2))
    assert B.data.tolist() == [0.0]
    C = Csr.from_coo([0, 0, 0], [1, 1, 1], [1e16, -1e16, 1.0], (1, 2))
    assert C.data.tolist() == [1.0]


def test_eliminate_zeros_and_empty() -> None:
    A = Csr.from_coo([0, 1, 1, 2], [0, 0, 1, 2], [1.0, 0.0, 2.0, 0.0], (3, 3))
    B = A.eliminate_zeros()
    assert B.nnz == 2
    assert B.indptr.tolist() == [0, 1, 2, 2]
    assert B.toarray().tolist() == A.toarray().tolist()
    E = Csr.empty(2, 4)
    assert E.toarray().tolist() == [[0.0] * 4] * 2
    assert (E @ np.ones(4)).tolist() == [0.0, 0.0]


def test_bad_triplets_refused() -> None:
    with pytest.raises(ValueError, match="one length"):
        Csr.from_coo([0, 1], [0], [1.0, 2.0], (2, 2))
    with pytest.raises(ValueError, match="outside the shape"):
        Csr.from_coo([0, 2], [0, 0], [1.0, 2.0], (2, 2))
    with pytest.raises(ValueError, match="rows each"):
        hstack([Csr.empty(2, 1), Csr.empty(3, 1)])


def test_large_products_go_through_scipy_with_the_same_sums(monkeypatch) -> None:
    import persimon._sparse as sparse

    r, c, v = _triplets(5, 40, 30, 600)
    x = np.random.default_rng(6).standard_normal(30)
    w = np.random.default_rng(7).standard_normal((30, 2))
    small = Csr.from_coo(r, c, v, (40, 30))
    by_numpy, by_numpy_2d = small @ x, small @ w
    monkeypatch.setattr(sparse, "SCIPY_PRODUCT_NNZ", 1)
    big = Csr.from_coo(r, c, v, (40, 30))
    np.testing.assert_array_equal(big @ x, by_numpy)  # exact: the switch changes no result
    np.testing.assert_array_equal(big @ w, by_numpy_2d)
    assert "_scipy" in big.__dict__  # it did take scipy's path
