"""Exact coverage arcs ``F(q) = {s : |γ(s) - q| ≤ ρ}`` of a closed-disk footprint on a polyline.

Algorithm of :func:`disk_coverage` (all steps vectorised over flat arrays):

1. *Chunks.* Each segment is cut into ``ceil(ℓ / 2ρ)`` equal chunks, so a chunk's bounding
   ball (centre at its midpoint, radius ``ρ + chunk length / 2 ≤ 2ρ``) is tight even for long
   user segments.
2. *Candidates.* A uniform grid of the points (:mod:`persimon.geometry._candidates`, sorts
   and binary searches) answers one ball query per chunk; every point within ``ρ`` of a
   chunk lies in its ball, so work grows with the number of (point, chunk) pairs that are
   near, not with points × segments.
3. *Quadratic.* For a pair, ``|P_0 + u d - q|² = ρ²`` has roots ``u = u_⊥ ± sqrt(ρ² - h²) / ℓ``
   with ``u_⊥`` the foot of the perpendicular and ``h`` the signed distance to the line
   (a cross product, which avoids the cancellation of the textbook discriminant). The piece is
   that interval clipped to the chunk, kept only if it has positive length: an exact
   tangency (``h = ρ``) or a disk that only touches a chunk end gives a single point, which
   is dropped (it has measure zero, so no ``τ`` changes). "Zero" and "touching" allow for
   rounding: ends within ``snap = 1e-13 (L + ρ + max |vertex coordinate|)`` metres of a chunk
   bound are moved onto it, pieces not longer than ``snap`` are dropped, and a line closer
   than ``snap`` to tangency counts as tangent (tangency is ill-conditioned: a rounding
   error ``δ`` in ``h`` would make a spurious piece ``2 sqrt(2ρδ)`` long). So arcs shorter
   than ``2 sqrt(2ρ snap)`` may be missed; no other arc
   changes by more than rounding (for L = 300 m, ρ = 2 m and coordinates up to 100 m,
   ``snap`` = 4e-11 m and only arcs shorter than 25 µm can vanish).
4. *Merge.* Candidates are generated chunk by chunk (in ``s`` order) and each piece lies in
   its chunk's range, so a stable sort by point alone orders every point's pieces by start,
   and they never overlap. A new arc starts where a piece begins strictly after the previous
   piece of its point ends; pieces that touch (equal end and start, at a shared vertex or
   chunk boundary, where both use the same stored arc length) are merged.
5. *Wrap-around.* A point whose first arc starts at 0 and last arc ends at ``L`` gets one arc
   ``[a, b + L]``; a point covered for the whole loop keeps ``[0, L]``.

From :data:`COMPILED_MIN_POINTS` points on, with numba installed (the ``fast`` extra), steps
2-5 run compiled point by point on a grid of the chunks instead
(:mod:`persimon.geometry._coverage_kernel`): the same arithmetic, the same arcs bit for bit
(tested), and no (point, chunk) pair arrays.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen, unique
from persimon.errors import InputError
from persimon.geometry._candidates import ball_candidates
from persimon.geometry._path import MAX_COORDINATE

if TYPE_CHECKING:
    from scipy import sparse

    from persimon.geometry._path import ClosedPath
    from persimon.motion import SpeedProfile

__all__ = ["CoverageArcs", "aligned_breakpoints", "disk_coverage"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class CoverageArcs:
    """The coverage sets ``F(q_i)`` of one robot for every point, as a CSR arc list.

    Parameters
    ----------
    length : float
        Path length ``L`` in metres.
    n_points : int
        Number of points ``N``.
    indptr : array_like of int, shape (N + 1,)
        The arcs of point ``i`` are rows ``indptr[i]:indptr[i + 1]`` of ``start``/``end``.
    start, end : array_like, shape (K,)
        Arc ends in metres: ``0 <= start < L`` and ``start < end <= start + L``. An arc with
        ``end > L`` wraps around ``s = 0``; the whole loop is ``[0, L]``. Arcs of one point are
        sorted by ``start``, disjoint and do not touch.

    Examples
    --------
    >>> from persimon.geometry import ClosedPath, disk_coverage
    >>> square = ClosedPath.polyline([[0, 0], [4, 0], [4, 4], [0, 4]])
    >>> arcs = disk_coverage(square, 1.0, [[2.0, 0.5], [0.0, 0.0], [2.0, 2.0]])
    >>> arcs.arcs_of(1).tolist()          # the corner at s = 0: one arc across the wrap
    [[15.0, 17.0]]
    >>> arcs.counts().tolist(), np.round(arcs.covered_length(), 6).tolist()   # 2 sqrt(1 - 0.5²)
    ([1, 1, 0], [1.732051, 2.0, 0.0])
    """

    length: float
    n_points: int
    indptr: IntArray
    start: FloatArray
    end: FloatArray

    def __post_init__(self) -> None:
        indptr = frozen(self.indptr, np.intp)
        start = frozen(self.start)
        end = frozen(self.end)
        n = int(self.n_points)
        if indptr.shape != (n + 1,) or start.shape != end.shape or start.ndim != 1:
            msg = (
                f"CoverageArcs needs indptr of shape ({n + 1},) and start/end of equal shape "
                f"(K,) (got {indptr.shape}, {start.shape}, {end.shape})"
            )
            raise InputError(msg)
        if indptr[0] != 0 or indptr[-1] != start.size or np.any(np.diff(indptr) < 0):
            msg = "CoverageArcs indptr must rise from 0 to the number of arcs"
            raise InputError(msg)
        object.__setattr__(self, "length", float(self.length))
        object.__setattr__(self, "n_points", n)
        object.__setattr__(self, "indptr", indptr)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)

    @property
    def n_arcs(self) -> int:
        """Total number of arcs ``K``."""
        return int(self.start.size)

    def point_index(self) -> IntArray:
        """Point of each arc, shape (K,)."""
        return np.repeat(np.arange(self.n_points, dtype=np.intp), self.counts())

    def counts(self) -> IntArray:
        """Number of arcs ``m(q_i)`` per point, shape (N,)."""
        return np.diff(self.indptr)

    def covered_length(self) -> FloatArray:
        """Measure ``|F(q_i)|`` of each coverage set, metres, shape (N,)."""
        return np.bincount(
            self.point_index(), weights=self.end - self.start, minlength=self.n_points
        ).astype(np.float64)

    def arcs_of(self, i: int) -> FloatArray:
        """Arcs of point ``i`` as an ``(m, 2)`` array of ``[start, end]``, metres."""
        i = int(i)
        if not 0 <= i < self.n_points:
            msg = f"point index {i} is out of range for {self.n_points} points"
            raise InputError(msg)
        lo, hi = self.indptr[i], self.indptr[i + 1]
        return np.column_stack((self.start[lo:hi], self.end[lo:hi]))

    def _flat_pieces(self) -> tuple[IntArray, FloatArray, FloatArray]:
        """Arcs split at ``L`` into pieces inside ``[0, L]``: (point, a, b)."""
        pt = self.point_index()
        L = self.length
        wraps = self.end > L
        a = np.concatenate((self.start, np.zeros(int(wraps.sum()))))
        b = np.concatenate((np.minimum(self.end, L), self.end[wraps] - L))
        return np.concatenate((pt, pt[wraps])), a, b

    def _check_breakpoints(self, breakpoints: ArrayLike) -> FloatArray:
        b = np.asarray(breakpoints, dtype=np.float64)
        L = self.length
        ok = (
            b.ndim == 1
            and b.size >= 2
            and bool(np.all(np.isfinite(b)))
            and b[0] == 0.0
            and bool(np.all(np.diff(b) > 0))
            and abs(b[-1] - L) <= 1e-9 * max(1.0, L)
        )
        if not ok:
            msg = (
                f"breakpoints must increase strictly from 0 to the path length {L} m "
                f"(got {b.size} values from {b[:1].tolist()} to {b[-1:].tolist()})"
            )
            raise InputError(msg)
        b = b.copy()
        b[-1] = L  # a profile's rounding of L must not leave a sliver of arc outside
        return b

    def cell_overlap(self, breakpoints: ArrayLike) -> sparse.csr_array:
        """Overlap ``Φ_ij = |F(q_i) ∩ [b_j, b_{j+1})|`` of every coverage set with every cell.

        Parameters
        ----------
        breakpoints : array_like, shape (J + 1,)
            Cell boundaries, strictly increasing from 0 to ``L`` (metres).

        Returns
        -------
        scipy.sparse.csr_array, shape (N, J)
            Overlaps in metres; row sums equal :meth:`covered_length`.

        Notes
        -----
        Wrap-around arcs are split at ``L``. An arc ``[a, b]`` with ``a`` in cell ``j_a`` and
        ``b`` in cell ``j_b`` (``b`` on a boundary counts in the cell before) contributes
        ``b_{j_a + 1} - a`` to ``j_a``, full cell lengths to the cells strictly between and
        ``b - b_{j_b}`` to ``j_b`` (``b - a`` if ``j_a = j_b``); repeated (point, cell) entries
        are summed.

        Examples
        --------
        >>> arcs = CoverageArcs(10.0, 1, [0, 1], [8.0], [13.0])     # wraps: [8, 10] + [0, 3]
        >>> arcs.cell_overlap([0.0, 2.5, 5.0, 10.0]).toarray().tolist()
        [[2.5, 0.5, 2.0]]
        """
        from scipy import sparse  # ~0.1 s to import: the solve path does not need it

        b = self._check_breakpoints(breakpoints)
        J = b.size - 1
        pt, a, e = self._flat_pieces()
        keep = e > a
        pt, a, e = pt[keep], a[keep], e[keep]
        ja = np.clip(np.searchsorted(b, a, side="right") - 1, 0, J - 1)
        jb = np.clip(np.searchsorted(b, e, side="left") - 1, 0, J - 1)
        jb = np.maximum(jb, ja)
        span = jb - ja + 1
        rows = np.repeat(pt, span)
        first = np.repeat(np.cumsum(span) - span, span)
        cols = np.repeat(ja, span) + (np.arange(rows.size) - first)
        lo = np.maximum(np.repeat(a, span), b[cols])
        hi = np.minimum(np.repeat(e, span), b[cols + 1])
        data = np.maximum(hi - lo, 0.0)
        out = sparse.coo_array((data, (rows, cols)), shape=(self.n_points, J)).tocsr()
        out.sum_duplicates()
        return out

    def _check_profile(self, profile: SpeedProfile) -> None:
        if abs(profile.length - self.length) > 1e-9 * max(1.0, self.length):
            msg = (
                f"speed profile is for a path of length {profile.length} m but the coverage "
                f"arcs are for length {self.length} m; use the profile of this robot"
            )
            raise InputError(msg)

    def tau(self, profile: SpeedProfile) -> FloatArray:
        """Time per lap ``τ(q_i) = Σ_j Φ_ij / v_j`` that the footprint covers each point, s.

        Exact for any piecewise-constant profile, whatever its breakpoints.

        Examples
        --------
        >>> from persimon.motion import SpeedProfile
        >>> arcs = CoverageArcs(10.0, 2, [0, 1, 1], [8.0], [13.0])
        >>> arcs.tau(SpeedProfile([0.0, 2.0, 10.0], [1.0, 2.0])).tolist()  # 2/1 + 1/2 + 2/2
        [3.5, 0.0]
        """
        self._check_profile(profile)
        phi = self.cell_overlap(profile.breakpoints)
        return np.asarray(phi @ profile.slowness, dtype=np.float64)

    def to_json_lists(self) -> list[list[list[float]]]:
        """Per point, the list of ``[start, end]`` arcs in metres (JSON-ready floats)."""
        pairs = np.column_stack((self.start, self.end)).tolist()
        ip = self.indptr.tolist()
        return [pairs[ip[i] : ip[i + 1]] for i in range(self.n_points)]


def _stable_order(keys: IntArray, n: int) -> IntArray:
    """Stable argsort of integer keys in ``[0, n)``: LSD radix sort in 16-bit digits.

    numpy sorts ``uint16`` with a stable radix sort, which is about twice as fast as its
    timsort on 64-bit integers for the hundreds of thousands of pieces of a large scenario.
    """
    order = np.argsort((keys & 0xFFFF).astype(np.uint16), kind="stable")
    shift = 16
    while (n - 1) >> shift:
        digit = ((keys[order] >> shift) & 0xFFFF).astype(np.uint16)
        order = order[np.argsort(digit, kind="stable")]
        shift += 16
    return order


#: Points from which :func:`disk_coverage` runs the compiled kernel when numba is installed
#: (below, importing numba and loading its machine code costs more than it saves).
COMPILED_MIN_POINTS = 20_000


def _compiled(n_points: int) -> bool:
    return n_points >= COMPILED_MIN_POINTS and importlib.util.find_spec("numba") is not None


def _chunks(path: ClosedPath, radius: float) -> tuple[IntArray, FloatArray, FloatArray]:
    """Split segments into chunks of length ≤ 2ρ: (segment, s_start, s_end) per chunk."""
    cum = path.cumulative
    seg_len = np.diff(cum)
    # Chunks no shorter than L / 2^20, so a footprint tiny against the path cannot ask for
    # billions of queries; longer chunks only mean looser balls, never wrong arcs.
    chunk = max(2.0 * radius, float(cum[-1]) / 2.0**20)
    n = np.maximum(1, np.ceil(seg_len / chunk)).astype(np.intp)
    seg = np.repeat(np.arange(seg_len.size, dtype=np.intp), n)
    j = np.arange(seg.size) - np.repeat(np.cumsum(n) - n, n)
    s0 = cum[seg] + (j / n[seg]) * seg_len[seg]
    # Chunk ends are the next chunk's start, and exactly the next vertex's arc length at a
    # segment end, so pieces meeting there compare equal and merge.
    s1 = np.append(s0[1:], cum[-1])
    return seg, s0, s1


def disk_coverage(path: ClosedPath, radius: float, xy: ArrayLike) -> CoverageArcs:
    """Exact coverage arcs of a closed disk footprint of radius ``ρ`` for every point.

    ``F(q) = {s ∈ [0, L) : |γ(s) - q| ≤ ρ}`` on the polyline ``path`` (see the module notes for
    the algorithm). Zero-length pieces (tangency) are dropped; pieces that touch are merged,
    across vertices and across ``s = 0``.

    Parameters
    ----------
    path : ClosedPath
        The robot's path.
    radius : float
        Footprint radius ``ρ`` in metres, > 0.
    xy : array_like, shape (N, 2)
        Points in metres.

    Returns
    -------
    CoverageArcs

    Raises
    ------
    InputError
        A non-positive radius or points that are not a finite (N, 2) array.

    Examples
    --------
    >>> from persimon.geometry import ClosedPath
    >>> square = ClosedPath.polyline([[0, 0], [4, 0], [4, 4], [0, 4]])
    >>> arcs = disk_coverage(square, 1.0, [[2.0, 0.0], [2.0, 1.0], [2.0, 2.0]])
    >>> arcs.to_json_lists()       # chord 2 sqrt(1 - 0²), tangent (dropped), far away
    [[[1.0, 3.0]], [], []]
    """
    rho = float(radius)
    if not (0 < rho <= MAX_COORDINATE):
        msg = (
            f"footprint radius must be a length > 0 m and at most {MAX_COORDINATE:g} m "
            f"(got {radius})"
        )
        raise InputError(msg)
    q = np.asarray(xy, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 2:
        msg = f"points must be an (N, 2) array of [x, y] in metres (got shape {q.shape})"
        raise InputError(msg)
    if not np.all(np.abs(q) <= MAX_COORDINATE):
        bad = int(np.flatnonzero(~np.all(np.abs(q) <= MAX_COORDINATE, axis=1))[0])
        msg = (
            f"points[{bad}] {tuple(q[bad].tolist())} must have finite coordinates within "
            f"±{MAX_COORDINATE:g} m"
        )
        raise InputError(msg)
    N = q.shape[0]
    # The stored last cumulative length, so that pieces ending on the last vertex equal L.
    L = float(path.cumulative[-1])
    empty = np.zeros(0)
    if N == 0:
        return CoverageArcs(L, 0, np.zeros(1, dtype=np.intp), empty, empty)

    # 1-2. Chunks and their candidate points.
    seg, s0, s1 = _chunks(path, rho)
    P0 = path.vertices[seg]
    d = (np.roll(path.vertices, -1, axis=0) - path.vertices)[seg]
    seg_len = np.diff(path.cumulative)[seg]
    cum0 = path.cumulative[seg]
    centre = P0 + (((s0 + s1) * 0.5 - cum0) / seg_len)[:, None] * d
    # The small relative slack keeps points at exactly the ball radius (rounding) inside;
    # extra candidates are harmless, the quadratic rejects them.
    ball = (rho + 0.5 * (s1 - s0)) * (1.0 + 1e-9)
    # Rounding scale of arc lengths here: a few hundred ulp of the largest magnitudes
    # involved (s up to L, coordinates, ρ); gaps and pieces shorter than this are rounding.
    snap = 1e-13 * (L + rho + float(np.max(np.abs(path.vertices))))
    # Distances use the segment's own length |d|; the stored arc lengths (a cumulative sum,
    # off by rounding of L, which matters relative to a very short segment) only place the
    # piece in s, through the per-chunk scale ℓ_stored / |d| (1 up to rounding).
    true_len = np.hypot(d[:, 0], d[:, 1])
    scale = seg_len / true_len
    if _compiled(N):
        from persimon.geometry._coverage_kernel import grid_coverage

        indptr, starts, ends = grid_coverage(q, P0, d, true_len, cum0, scale, s0, s1, centre,
                                             ball, rho, snap, L)
        return CoverageArcs(L, N, indptr, starts, ends)
    pt, ch = ball_candidates(q, centre, ball)
    if pt.size == 0:
        return CoverageArcs(L, N, np.zeros(N + 1, dtype=np.intp), empty, empty)

    # 3. Quadratic per candidate pair, in arc length along the segment. Coordinates are
    # gathered as separate x and y arrays: contiguous 1-D gathers and products take a third
    # of the time of the same arithmetic on columns of (K, 2) arrays (the same values).
    dkx = np.ascontiguousarray(d[:, 0])[ch]
    dky = np.ascontiguousarray(d[:, 1])[ch]
    lk = true_len[ch]
    wx = np.ascontiguousarray(q[:, 0])[pt] - np.ascontiguousarray(P0[:, 0])[ch]
    wy = np.ascontiguousarray(q[:, 1])[pt] - np.ascontiguousarray(P0[:, 1])[ch]
    along = (wx * dkx + wy * dky) / lk  # metres from P0 to the foot
    h = np.abs(wx * dky - wy * dkx) / lk  # distance to the line
    # Tangency is ill-conditioned (a rounding error δ in h makes a piece of length
    # 2 sqrt(2ρδ)), so distances within `snap` of ρ count as tangent: no piece.
    inside = h < rho - snap
    pt, ch, along, h = pt[inside], ch[inside], along[inside], h[inside]
    half = np.sqrt((rho - h) * (rho + h))
    base, sc, lo, hi = cum0[ch], scale[ch], s0[ch], s1[ch]
    a = np.maximum(base + (along - half) * sc, lo)
    b = np.minimum(base + (along + half) * sc, hi)
    # Snap ends within rounding of a chunk bound onto the stored bound *exactly*, so that
    # pieces meeting at a vertex compare equal (and merge) even when the disk boundary passes
    # through the vertex, where the roots land a few ulp either side of it.
    a = np.where(a - lo <= snap, lo, a)
    b = np.where(hi - b <= snap, hi, b)
    pos = b - a > snap  # zero-length pieces (tangency, touching a chunk end) are dropped
    pt, a, b = pt[pos], a[pos], b[pos]
    if pt.size == 0:
        return CoverageArcs(L, N, np.zeros(N + 1, dtype=np.intp), empty, empty)

    # 4. Merge touching pieces per point. Candidates come in chunk order, chunks in s order,
    # and each piece lies inside its own chunk's range, so a *stable* sort by point alone
    # orders every point's pieces by start, and consecutive pieces of a point never overlap:
    # a piece continues the current arc exactly when it starts where the previous one ends.
    order = _stable_order(pt, N)
    pt, a, b = pt[order], a[order], b[order]
    K = pt.size
    new = np.ones(K, dtype=bool)
    new[1:] = (pt[1:] != pt[:-1]) | (a[1:] > b[:-1])
    starts = a[new]
    last = np.append(np.flatnonzero(new)[1:] - 1, K - 1)
    ends = b[last]
    arc_pt = pt[new]

    # 5. Wrap-around: first arc from 0 and last arc to L of the same point become one arc.
    counts = np.bincount(arc_pt, minlength=N)
    indptr = np.concatenate(([0], np.cumsum(counts)))
    has = counts >= 2
    f_idx = indptr[:-1][has]
    l_idx = indptr[1:][has] - 1
    join = (starts[f_idx] == 0.0) & (ends[l_idx] == L)
    if np.any(join):
        ends[l_idx[join]] = ends[f_idx[join]] + L
        keep = np.ones(starts.size, dtype=bool)
        keep[f_idx[join]] = False
        starts, ends, arc_pt = starts[keep], ends[keep], arc_pt[keep]
        counts = np.bincount(arc_pt, minlength=N)
        indptr = np.concatenate(([0], np.cumsum(counts)))
    return CoverageArcs(L, N, indptr, starts, ends)


def aligned_breakpoints(
    arcs_list: CoverageArcs | Iterable[CoverageArcs | ArrayLike],
    length: float,
    merge_tolerance: float = 0.0,
) -> FloatArray:
    """Cell boundaries at every arc endpoint (mod ``L``), plus 0 and ``L``.

    On these *aligned* cells every ``F(q)`` is a union of whole cells, so controllers constant
    on them are as good as any position-dependent controller (theory §3).

    Parameters
    ----------
    arcs_list : CoverageArcs or iterable of CoverageArcs or (m, 2) arrays
        Arcs on one path (of length ``length``).
    length : float
        Path length ``L`` in metres.
    merge_tolerance : float, default 0
        Cuts closer than this (metres) are merged: sorted cuts whose gaps are all below the
        tolerance form a cluster, represented by its first cut (0 and ``L`` always stay, and
        win their clusters). Every returned cell is then at least ``merge_tolerance`` long,
        but an arc endpoint may lie inside a cell, up to the
        cluster's span from its boundary: ``Φ`` stays exact (it is computed for any cells),
        only the optimality claim above becomes approximate. 0 merges only equal cuts.

    Returns
    -------
    ndarray, shape (J + 1,)
        Strictly increasing from 0 to ``L``.

    Examples
    --------
    >>> arcs = CoverageArcs(10.0, 2, [0, 1, 2], [8.0, 2.0], [13.0, 2.05])
    >>> aligned_breakpoints(arcs, 10.0).tolist()
    [0.0, 2.0, 2.05, 3.0, 8.0, 10.0]
    >>> aligned_breakpoints(arcs, 10.0, merge_tolerance=0.1).tolist()
    [0.0, 2.0, 3.0, 8.0, 10.0]
    """
    L = float(length)
    tol = float(merge_tolerance)
    if not (math.isfinite(L) and L > 0):
        msg = f"path length must be a finite length > 0 m (got {length})"
        raise InputError(msg)
    if not (math.isfinite(tol) and tol >= 0):
        msg = f"merge_tolerance must be a finite length >= 0 m (got {merge_tolerance})"
        raise InputError(msg)
    items: Sequence[CoverageArcs | ArrayLike]
    items = [arcs_list] if isinstance(arcs_list, CoverageArcs) else list(arcs_list)
    cuts = [np.array([0.0, L])]
    for item in items:
        if isinstance(item, CoverageArcs):
            cuts.extend((item.start, item.end))
        else:
            arr = np.asarray(item, dtype=np.float64).reshape(-1)
            cuts.append(arr)
    c = np.concatenate(cuts)
    # Arc ends in (L, 2L) are wrap-around ends; L itself stays L (it is the last cut).
    c = np.where((c < 0) | (c > L), np.mod(c, L), c)
    c = unique(np.clip(c, 0.0, L))
    if tol > 0:
        # A cut starts a new cluster when its gap to the previous cut is at least tol.
        new = np.ones(c.size, dtype=bool)
        new[1:] = np.diff(c) >= tol
        reps = c[new]
        # L belongs to the last cluster; it replaces that cluster's representative.
        reps[-1] = L
        c = reps if reps.size >= 2 else np.array([0.0, L])
    return c
