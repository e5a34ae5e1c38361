"""Exact Euclidean distance to a surface made of triangles: a terrain TIN, a closed mesh or an open one.

Problem
-------
Given triangles ``T_1 .. T_F`` (vertices ``(V, 3)``, faces ``(F, 3)``), find for many points ``p`` the distance
``d(p) = min_f dist(p, T_f)`` to their union, for many segments ``[a, b]`` the least distance
``min_f min_{x in [a, b]} dist(x, T_f)``, and the side a point is on: below a height field, inside a solid.
Every answer is exact (the same number as a brute-force pass over all triangles, up to float rounding), in memory
bounded by blocks of :data:`apf.geometry.BLOCK_ELEMENTS` array elements, vectorised with numpy, the exact scans
compiled (Numba, :mod:`apf.obstacles._kernels`).

Method
------
**Point to triangle** (:func:`_point_triangle`): where the point's projection onto the triangle's plane falls in
the triangle, the distance is the plane's, ``|n . (p - a)|``; elsewhere it is the least distance to the three edges
(point-segment, clamped). The inside test uses the inward in-plane edge normals ``m = n x e`` (precomputed):
``m . (p - vertex) >= 0`` for the three edges, with no projection needed since ``m`` is orthogonal to ``n``; a point
misjudged by rounding lies within rounding of an edge, where both formulas agree. The unit normal from the cross
product is accurate to about ``eps / sin(angle)``, which bounds the error for slivers; triangles thinner than 1e-8
(twice the area below 1e-8 of the longest edge squared) are measured by their edges alone, within their width.
(Ericson's region method, *Real-Time Collision Detection* 5.1.5, was tried first: its barycentric products lose
precision as ``1 / sin^2``; it was 1e-5 off on slivers 1e-6 thin where this is 1e-11.)

**Segment to triangle** (:func:`_segment_triangle`): zero when the segment crosses the triangle's plane at a point
inside the triangle. Otherwise some closest pair holds a segment end or a point of the triangle's boundary: were both
closest points interior, their difference would be orthogonal to the plane and to the segment, so the segment would
be parallel to the plane and could slide, at constant distance, until an end or the boundary is reached. So the
distance is the least of: the two ends' point-triangle distances, the three vertices' distances to the segment, and
the three segment-edge distances at the critical pair of the two lines (clamped into both segments: every candidate
is a true distance between a point of the segment and one of the triangle, never below the answer, and the least
one is the answer). Parallel, degenerate and zero-length cases leave the critical pair meaningless but still a true
distance, and the end-point candidates hold the minimum there.

**Candidate pruning** (what makes it exact and fast): every triangle ``f`` lies in its axis-aligned box ``B_f``
(its vertices' least and largest coordinates, grown by ``1e-12`` of the largest coordinate against the rounding of
the kernels' ``a + ab``, ``a + ac``), so a query (a point, or a segment: centre ``m`` its midpoint, reach ``rho``
half its length, and its own box ``Q``) is at least ``max(dist(m, B_f) - rho, gap(Q, B_f))`` from it. The boxes
sit in a hierarchy (:class:`_Tree`): the triangles sorted along a Morton curve of their box centres, leaves of 8
consecutive ones, every level above grouping 4 consecutive nodes in a box that holds theirs (empty boxes pad the
last group), so the same bound holds for every triangle below a node. A query first evaluates the triangles of
its 4 nearest centroids (a k-d tree; for a segment ``best`` starts at its ends' distances): ``best``, an upper
bound of the answer. It then descends, all queries at once, from the deepest level with at most 16 nodes (all of
them tested) to the leaves, keeping a node only while its bound is below ``best``; a leaf's triangles are
evaluated only when their own lower bounds are below ``best``: the box bound, their plane (``|n . p - n . a|``: the
triangle lies in its plane; for a segment 0 if it crosses the plane, else the nearer end's), and for a segment the
capsule bound ``dist(c, [a, b]) - r`` of the triangle's box (centre ``c``, half-diagonal ``r``). A dropped node
or triangle has a bound at least ``best``, which only decreases: nothing that could hold the minimum is skipped,
and the result is the brute-force minimum (the same numbers, since the minimum over the same per-triangle values
does not depend on the order). The descent runs in pieces of bounded size, nearest-first. The exact scans (points,
segments, plan views) run compiled, one query at a time, best first down the same boxes (the node of least bound
next; the plane bound trusted only beyond its rounding, so the result is the least over every triangle whatever the
order), the queries taken along a Morton curve so that neighbours reuse the cache; their per-triangle values are
these numpy kernels' written out with the same operations in the same order, so their results are the same floats
(tested bit for bit against the least numpy value over every triangle), 4 to 14 times faster than the numpy scan
(points and segments on a 93,000-triangle DEM). Only the scan with a tolerance runs in numpy. The triangles and
their packed rows are stored in the tree's order, so that a leaf's sit side by side in memory.
Long triangles among short ones (a cylinder's sides next to its caps' fans) would keep that bound loose near
them, so the distances run on pieces: a triangle longer than 4 times the median longest edge is bisected at the
midpoint of its longest edge until it is not (the same set, up to the rounding of the midpoints; at most
``max(F, 50,000)`` triangles are added, longest first; the plan-view and rim tests keep the faces as given).
With a tolerance (``distance(points, tol)``) ``best`` is replaced by ``best - tol`` in every test: the answer is then
an upper bound within ``tol`` of the distance (what the mesh obstacle's field grid needs, much faster where many
triangles are nearly equally near, as inside a sphere).

**Sides.** ``height_field``: a point is below when it lies over the surface's plan-view footprint and below the
surface's height there (:meth:`TriangleSurface.height`: the triangles whose plan view holds ``(x, y)``, found with
the same hierarchy over their plan-view boxes, grown by ``4e-12`` of the largest coordinate, more than the
barycentric tolerance reaches: a node is kept while its box holds the point); points outside the footprint count
as above. ``closed``: a solid, inside where its **winding number** is not zero. The faces are first turned to
agree with their neighbours (:func:`orient`: across an edge of two faces, one uses it each way) and each piece (faces
joined by edges, :func:`components`) to point out of itself (:func:`outward`: the volume it bounds positive), so
that a shell nested in another or overlapping it adds to the solid whatever its winding was. A triangle repeated
counts once (a face and its reverse cancel: :func:`_net`), and what is left open (a hole; the edges whose uses do not
cancel) is closed by fans from the mean of each hole's vertices (:func:`closing_fans`), which take part in the
distances as well. The faces less the weighted fans are then a closed chain, whose winding number ``w`` is an
integer off its triangles: the generalised winding number (Jacobson et al. 2013, the sum of the triangles' signed
solid angles over ``4 pi``, :func:`solid_angles`) of the closed-up solid, 1 inside one shell, 2 inside two, 0
outside. It is counted exactly and fast by **signed crossings** of a ray: the sum over the triangles the ray crosses
(its projection strictly inside theirs, beyond the point, by the same 2-D machinery in the plane across the ray) of
+1 where the triangle faces along the ray and -1 against (times its weight), for three rays in fixed generic
directions, the median deciding (a ray through an edge or a vertex, which can miscount, spoils at most one of them in
practice); points outside the bounding box are outside. For small flat holes that is the generalised winding number
of the faces themselves at least 1/2 in size (:meth:`TriangleSurface.winding_number` adds the fans' solid angles
back to give it exactly), and since the fans are part of the surface the signed distance changes sign only on it.
Summing solid angles over every triangle instead costs about 100 times as much (measured: 5 s against 50 ms for
1,000 points on 10,400 triangles). ``open``: no sides, the signed distance is the distance.

**Signed segment distance** (:meth:`TriangleSurface.signed_segment_distance`): the segment distance where both ends
are on the positive side and the segment does not meet the surface (then the whole segment is on the positive side:
for a closed mesh it would have to cross the surface to get in; for a height field it could also pass under the
rim of the footprint, which is tested: crossing, in plan view, a boundary edge below it; for a solid, the surface
includes its fans, so a segment through a hole meets them); elsewhere
``min(0, signed end distances)``, a value ``<= 0``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from apf._types import BoolArray, FloatArray, IntArray
from apf.errors import ArgumentError
from apf.geometry import BLOCK_ELEMENTS

__all__ = ["TriangleSurface", "KINDS", "closing_fans", "components", "hole_fractions", "orient", "outward",
           "solid_angles"]

KINDS = ("height_field", "closed", "open")
"""The kinds of surface: what "below"/"inside" means for the signed distance."""

_POINT_WORK = 64      # array elements per (point, triangle) pair in _point_triangle
_RIM_WORK = 40        # per (segment, rim edge) pair
_ANGLE_WORK = 40      # per (point, triangle) pair in solid_angles
_FIRST_K = 4          # nearest centroids whose triangles are evaluated first (the first upper bound)
_LEAF_TRIANGLES = 8   # triangles per leaf of the box hierarchy
_BRANCH = 4           # children per node of the box hierarchy (measured: 4 ahead of 2 and 8)
_TOP_NODES = 16       # a scan starts at the deepest level with at most this many nodes, all of them tested
_SORT_QUERIES = 64    # compiled scans of at least this many queries take them in Morton order
_LEAF = 32            # k-d tree leaf size (measured: 16 to 64 alike, 32 a little ahead)
_RADIUS_CLASS = 4.0   # radii within this factor share a k-d tree
_MAX_CLASSES = 6
_SPLIT = 4.0          # triangles longer than this times the median longest edge are split for the distances
_SPLIT_BUDGET = 50_000
_THIN = 1e-8          # a triangle with |ab x ac| <= _THIN * longest edge^2 is measured by its edges
_PLAN_TOL = 1e-12     # barycentric tolerance of "over the triangle" (height), relative to the triangle
_GRID_CELLS = 4       # a plan view's grid has at most this many cells per triangle

# generic ray directions for the inside test of closed meshes (no axis, diagonal or simple ratio)
_RAYS = np.array([[0.3017, 0.2113, 0.9297], [0.7071, -0.5183, 0.4811], [-0.4329, 0.8102, -0.3953]])


def _dot(x: np.ndarray, y: np.ndarray) -> FloatArray:
    out: FloatArray = np.einsum("...k,...k->...", x, y)
    return out


def _norm(x: np.ndarray) -> FloatArray:
    return np.sqrt(_dot(x, x))


def _point_segment(p: np.ndarray, a: np.ndarray, d: np.ndarray, dd: np.ndarray) -> FloatArray:
    """Distance from points ``p`` to segments ``a + t d``, ``t in [0, 1]`` (``dd = d . d``; 0 allowed)."""
    return _point_segment0(p - a, d, dd)


def _point_segment0(r: np.ndarray, d: np.ndarray, dd: np.ndarray) -> FloatArray:
    """Distance from points ``r`` to segments ``t d``, ``t in [0, 1]`` (``dd = d . d``; 0 allowed: then ``d = 0``
    and ``t = 0``)."""
    t = np.clip(_dot(r, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return _norm(r - t[..., None] * d)


def _point_triangle(p: np.ndarray, T: np.ndarray) -> FloatArray:
    """Distance from each point ``p_i`` (``(P, 3)``) to the triangle packed in ``T_i`` (``(P, 26)``, see
    :func:`_pack`): the distance to the triangle's plane where the point's projection falls inside the triangle
    (three in-plane edge normals say so), else the least distance to its three edges."""
    a, ab, ac, n = T[:, 0:3], T[:, 3:6], T[:, 6:9], T[:, 9:12]
    ap = p - a
    inside = ((_dot(T[:, 12:15], ap) >= 0) & (_dot(T[:, 15:18], ap) >= T[:, 24])
              & (_dot(T[:, 18:21], ap) >= T[:, 25]))            # never for a thin triangle (n = m = 0, k = 1)
    out = np.abs(_dot(n, ap))
    k = np.flatnonzero(~inside)
    if k.size:
        apk, abk, ack = ap[k], ab[k], ac[k]
        bpk = apk - abk
        edge_ab = _point_segment0(apk, abk, T[k, 21])
        edge_ac = _point_segment0(apk, ack, T[k, 22])
        out[k] = np.minimum(np.minimum(edge_ab, edge_ac), _point_segment0(bpk, ack - abk, T[k, 23]))
    return out


def _segment_triangle(a: np.ndarray, b: np.ndarray, T: np.ndarray) -> FloatArray:
    """Least distance between each segment ``a_i b_i`` and the triangle packed in ``T_i`` (the module's method)."""
    A, ab, ac, n = T[:, 0:3], T[:, 3:6], T[:, 6:9], T[:, 9:12]
    d = b - a
    dd = _dot(d, d)
    out = np.minimum(_point_triangle(a, T), _point_triangle(b, T))
    B, C = A + ab, A + ac
    for V in (A, B, C):
        out = np.minimum(out, _point_segment(V, a, d, dd))
    with np.errstate(divide="ignore", invalid="ignore"):
        for P, E in ((A, ab), (A, ac), (B, ac - ab)):     # the critical pair of the two lines, clamped
            r = a - P
            ee, bb, c, f = _dot(E, E), _dot(d, E), _dot(d, r), _dot(E, r)
            den = dd * ee - bb * bb
            s = np.clip(np.nan_to_num((bb * f - c * ee) / den, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
            t = np.clip(np.nan_to_num((dd * f - bb * c) / den, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
            out = np.minimum(out, _norm(r + s[:, None] * d - t[:, None] * E))
        da, db = _dot(n, a - A), _dot(n, b - A)            # n = 0 for thin triangles: never crossed here
        crosses = ((da > 0) & (db < 0)) | ((da < 0) & (db > 0))
        if crosses.any():
            k = np.flatnonzero(crosses)
            x = a[k] + (da[k] / (da[k] - db[k]))[:, None] * d[k] - A[k]
            Tk = T[k]
            inside = ((_dot(Tk[:, 12:15], x) >= 0) & (_dot(Tk[:, 15:18], x) >= Tk[:, 24])
                      & (_dot(Tk[:, 18:21], x) >= Tk[:, 25]))
            out[k[inside]] = 0.0
    return out


def _pieces(tri: np.ndarray) -> np.ndarray:
    """The triangles ``(N, 3, 3)`` the distances are computed on: the given ones ``(F, 3, 3)``, those longer than
    :data:`_SPLIT` times the median longest edge bisected (at the midpoint of their longest edge, orientation kept)
    until they are not, longest first, at most ``max(F, _SPLIT_BUDGET)`` more triangles in all. The pieces cover the
    same set (up to the rounding of the midpoints) with tighter boxes around them."""
    e2 = _edges2(tri)
    longest = e2.max(axis=1)
    target = _SPLIT * float(np.median(longest)) ** 0.5
    big = longest > target * target
    if not target > 0 or not big.any():
        return tri
    room = max(len(tri), _SPLIT_BUDGET)
    done = [tri[~big]]
    tri, e2, longest = tri[big], e2[big], longest[big]     # from here on: the triangles still too long
    for _ in range(64):
        if len(tri) == 0 or room <= 0:
            break
        if len(tri) > room:
            split = np.argsort(-longest, kind="stable")[:room]
            keep = np.ones(len(tri), dtype=bool)
            keep[split] = False
            done.append(tri[keep])
            tri, e2 = tri[split], e2[split]
        room -= len(tri)
        k = np.argmax(e2, axis=1)                           # edge k joins vertices k and k + 1
        order = (k[:, None] + np.arange(3)[None, :]) % 3
        t = np.take_along_axis(tri, order[:, :, None], axis=1)
        mid = 0.5 * (t[:, 0] + t[:, 1])
        new = np.concatenate([np.stack([t[:, 0], mid, t[:, 2]], axis=1), np.stack([mid, t[:, 1], t[:, 2]], axis=1)])
        e2 = _edges2(new)
        longest = e2.max(axis=1)
        big = longest > target * target
        done.append(new[~big])
        tri, e2, longest = new[big], e2[big], longest[big]
    done.append(tri)
    return np.concatenate(done)


def _edges2(tri: np.ndarray) -> np.ndarray:
    """Squared lengths of the edges ``v0 v1, v1 v2, v2 v0`` of triangles ``(N, 3, 3)``, ``(N, 3)``."""
    out = np.empty(tri.shape[:2])
    for k in range(3):
        d = tri[:, (k + 1) % 3] - tri[:, k]
        out[:, k] = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]
    return out


def _cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Cross products along the last axis of ``(..., 3)`` arrays (``numpy.cross``'s numbers, without its
    overhead)."""
    out = np.empty(np.broadcast_shapes(x.shape, y.shape))
    out[..., 0] = x[..., 1] * y[..., 2] - x[..., 2] * y[..., 1]
    out[..., 1] = x[..., 2] * y[..., 0] - x[..., 0] * y[..., 2]
    out[..., 2] = x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]
    return out


def _pack(tri: np.ndarray) -> np.ndarray:
    """Per triangle, what the kernels read, in one row (one gather per pair), ``(F, 26)``: ``a, ab, ac`` (0:9), the
    unit normal ``n`` (9:12), the inward in-plane normals of the edges ``m_ab = n x ab`` (12:15), ``m_bc`` (15:18),
    ``m_ca`` (18:21), the squared edge lengths ``|ab|^2, |ac|^2, |bc|^2`` (21:24) and the offsets ``m_bc . ab``,
    ``m_ca . ac`` (24:26) of the inside test ``m_ab . ap >= 0, m_bc . ap >= m_bc . ab, m_ca . ap >= m_ca . ac``.
    A thin triangle (see the module docstring) gets ``n = m = 0`` and offsets 1: never inside, measured by its
    edges."""
    a = np.ascontiguousarray(tri[:, 0])
    ab, ac = tri[:, 1] - a, tri[:, 2] - a
    bc = ac - ab
    cr = _cross(ab, ac)
    area2 = _norm(cr)
    l_ab, l_ac, l_bc = _dot(ab, ab), _dot(ac, ac), _dot(bc, bc)
    thin = area2 <= _THIN * np.maximum(np.maximum(l_ab, l_ac), l_bc)
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.where(thin[:, None], 0.0, cr / area2[:, None])
    m_ab, m_bc, m_ca = _cross(n, ab), _cross(n, bc), _cross(n, -ac)
    k_bc = np.where(thin, 1.0, _dot(m_bc, ab))
    k_ca = np.where(thin, 1.0, _dot(m_ca, ac))
    T = np.concatenate([a, ab, ac, n, m_ab, m_bc, m_ca] + [x[:, None] for x in (l_ab, l_ac, l_bc, k_bc, k_ca)], axis=1)
    T.setflags(write=False)
    return T


def _spread(v: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """The low 21 bits of each ``uint64`` moved to every third bit (for 63-bit Morton codes)."""
    v = v & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def _merge(G: np.ndarray) -> np.ndarray:
    """The boxes ``(m, 2 d)`` holding each group of boxes ``(m, k, 2 d)`` (rows ``lo, hi``)."""
    d = G.shape[2] // 2
    out = G[:, 0].copy()
    for j in range(1, G.shape[1]):
        np.minimum(out[:, :d], G[:, j, :d], out=out[:, :d])
        np.maximum(out[:, d:], G[:, j, d:], out=out[:, d:])
    return out


@dataclass(frozen=True)
class _Queries:
    """A batch of ``n`` queries of a scan (:meth:`_Tree.scan`, :meth:`_Index.scan`) and what to evaluate for them.

    Attributes
    ----------
    centre : numpy.ndarray
        ``(n, d)``: every query lies within ``reach`` of its centre (a point: itself; a segment: its midpoint), m.
    reach : numpy.ndarray
        ``(n,)``: how far each query reaches from its centre, m (0 for a point, half its length for a segment).
    evaluate : callable
        ``evaluate(i, j)``: the values (distances, m) of the queries ``i`` against the elements ``j`` (flat index
        arrays of one length).
    work : int
        Array elements ``evaluate`` uses per pair: pairs are evaluated in blocks of ``BLOCK_ELEMENTS // work``.
    lower : callable, optional
        ``lower(i, j)``: lower bounds of ``evaluate(i, j)``, cheaper, tested first (:meth:`_Tree.scan` only).
    """

    centre: FloatArray
    reach: FloatArray
    evaluate: Callable[[IntArray, IntArray], FloatArray]
    work: int
    lower: Callable[[IntArray, IntArray], FloatArray] | None = None


class _Tree:
    """A bounding-box hierarchy over triangles, and the exact least-value scan of the module docstring.

    The triangles are sorted along a Morton curve of their box centres; leaves hold :data:`_LEAF_TRIANGLES`
    consecutive ones, each level above groups :data:`_BRANCH` consecutive nodes (empty boxes pad the last group),
    and every node's box holds the boxes below it. The first upper bound comes from the triangles of the
    :data:`_FIRST_K` nearest centroids (a k-d tree).
    """

    def __init__(self, tri: np.ndarray, guard: float = 1e-12, nearest: bool = True):
        n, d = len(tri), tri.shape[2]
        self.d = d
        lo_t = np.minimum(np.minimum(tri[:, 0], tri[:, 1]), tri[:, 2])
        hi_t = np.maximum(np.maximum(tri[:, 0], tri[:, 1]), tri[:, 2])
        grow = guard * max(1.0, float(-lo_t.min()), float(hi_t.max()))   # the kernels' rounding of a + ab, a + ac
        self.boxes = np.concatenate([lo_t - grow, hi_t + grow], axis=1)          # (n, 2 d) per triangle
        centre = 0.5 * (lo_t + hi_t)
        self.c0, self.span = centre.min(axis=0), float(np.ptp(centre, axis=0).max())
        order = np.argsort(self._morton(centre), kind="stable")
        # the triangles are kept in this order (the owner's per-triangle rows too: ``rows[tree.order]``), so that a
        # leaf's triangles sit side by side in memory; numbers ``j`` in and out of the tree are of that order
        self.order = order
        self.rank = np.empty(n, dtype=np.intp)
        self.rank[order] = np.arange(n)
        self.boxes = self.boxes[order]
        leaves = -(-n // _LEAF_TRIANGLES)
        self.n = n
        empty = np.r_[np.full(d, np.inf), np.full(d, -np.inf)]          # padding: a box never near anything
        padded = np.vstack([self.boxes, np.tile(empty, (leaves * _LEAF_TRIANGLES - n, 1))])
        levels = [_merge(padded.reshape(leaves, _LEAF_TRIANGLES, 2 * d))]   # leaf i: triangles L i .. L i + L - 1
        while len(levels[-1]) > 1:
            L = levels[-1]
            m = -(-len(L) // _BRANCH)
            if m * _BRANCH > len(L):                          # empty boxes (lo = inf, hi = -inf): never near
                pad = np.tile(empty, (m * _BRANCH - len(L), 1))
                L = levels[-1] = np.vstack([L, pad])
            levels.append(_merge(L.reshape(m, _BRANCH, 2 * d)))
        self.levels = levels[::-1]                            # the root first, the leaves last
        self.top = max(k for k, L in enumerate(self.levels) if len(L) <= _TOP_NODES)
        # the compiled scans' view of the tree (apf.obstacles._kernels.Tree)
        self.compiled = (np.ascontiguousarray(np.concatenate(self.levels)),
                         np.cumsum([0] + [len(L) for L in self.levels]).astype(np.int64), self.boxes, _LEAF_TRIANGLES,
                         _BRANCH, max(1.0, float(np.abs(tri).max())))
        self._grid: _Grid | None = None
        self.kd = cKDTree((tri[:, 0] + tri[:, 1] + tri[:, 2]) / 3.0, leafsize=_LEAF, balanced_tree=False,
                          compact_nodes=False) if nearest else None

    @property
    def _scale(self) -> float:
        """Cells a metre of the Morton grid of the triangles' box centres (``2**21`` a side)."""
        return (2 ** 21 - 1) / self.span if self.span > 0 else 0.0

    def _morton(self, x: np.ndarray) -> NDArray[np.uint64]:
        """Morton codes of the points ``x`` ``(n, d)`` on the grid of the triangles' box centres (clamped to it)."""
        cells = np.clip((x - self.c0) * self._scale, 0, 2 ** 21 - 1)
        g = cells.astype(np.uint64)
        code = np.zeros(len(x), dtype=np.uint64)
        for axis in range(self.d):
            code |= _spread(g[:, axis]) << np.uint64(axis)
        return code

    def _sweep(self, centre: np.ndarray) -> IntArray:
        """The queries in the order the compiled scans take them: along the Morton curve of their centres (nearby
        queries one after the other walk the same nodes and triangles, which stay in the cache: 2.3 against 11 us
        a point, measured on a 93,000-triangle DEM)."""
        from apf.obstacles import _kernels

        if len(centre) < _SORT_QUERIES:
            return np.arange(len(centre))
        codes = _kernels.morton_codes(np.ascontiguousarray(centre, dtype=float), self.c0, self._scale)  # _morton's
        order: IntArray = np.argsort(codes, kind="stable")
        return order

    def points(self, p: np.ndarray, T: np.ndarray, plane: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out[i] = min(out[i], least distance from p_i to a triangle)`` over every triangle (rows ``T`` packed by
        :func:`_pack`, ``plane`` their planes, in the tree's order), in place; compiled."""
        from apf.obstacles import _kernels

        k = self._sweep(p)
        o = out[k]
        _kernels.point_distances(np.ascontiguousarray(p[k]), self.compiled, (T, plane), o)
        out[k] = o
        return out

    def segments(self, a: np.ndarray, b: np.ndarray, T: np.ndarray, plane: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out[i] = min(out[i], least distance between the segment a_i b_i and a triangle)`` over every triangle
        (as :meth:`points`), in place; compiled."""
        from apf.obstacles import _kernels

        k = self._sweep(0.5 * (a + b))
        o = out[k]
        _kernels.segment_distances(np.ascontiguousarray(a[k]), np.ascontiguousarray(b[k]), self.compiled, (T, plane),
                                   o)
        out[k] = o
        return out

    def plan(self, q: np.ndarray, hp: np.ndarray | None, data: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Over the plan-view triangles (rows of ``data``, :class:`_Plan`) whose boxes hold each point ``q_i``: with
        ``hp`` None, ``out[i]`` the least height of those ``q_i`` is over; else the sum of the weights of those
        crossed by the ray up from height ``hp_i`` (compiled, in place)."""
        from apf.obstacles import _kernels

        k = self._sweep(q)
        o, Q = out[k], np.ascontiguousarray(q[k])
        if hp is None:
            _kernels.plan_heights(Q, self.grid(), self.boxes, data, _PLAN_TOL, o)
        else:
            _kernels.plan_crossings(Q, np.ascontiguousarray(hp[k]), self.compiled, data, o)
        out[k] = o
        return out

    def grid(self) -> _Grid:
        """The plan-view triangles (``d = 2``) by cell of a uniform grid (:func:`_plan_grid`), built at first use."""
        if self._grid is None:
            self._grid = _plan_grid(self.boxes)
        return self._grid

    def nearest(self, centre: np.ndarray, k: int) -> np.ndarray:
        """The triangles of the ``k`` nearest centroids of each query, ``(n, k)``."""
        assert self.kd is not None          # a tree built for distances (nearest=True): only those are asked
        k = min(k, self.kd.n)
        _, j = self.kd.query(centre, k=k)
        out: IntArray = self.rank[np.asarray(j).reshape(len(centre), k)]
        return out

    def scan(self, queries: _Queries, out: np.ndarray, *, tol: float | np.ndarray = 0.0) -> np.ndarray:
        """``out[i] = min(out[i], evaluate(i, j))`` over every triangle ``j`` that could be below ``out[i] - tol[i]``,
        in place, for queries that lie within ``reach_i`` of ``centre_i``: the fields of ``queries``.

        First the triangles of the :data:`_FIRST_K` nearest centroids (an upper bound). Then, root to leaves, a
        node is kept only while its box's lower bound (``dist(centre_i, box) - reach_i``) is below
        ``out[i] - tol[i]``; a leaf's triangles, by their own boxes and ``lower(i, j)``. A node or triangle dropped
        has a bound at least ``out[i] - tol[i]`` (``out`` only decreases), so nothing dropped could be below the
        result by more than ``tol``: with ``tol = 0`` the result is the least value over all triangles, with
        ``tol > 0`` an upper bound at most ``tol`` above it.
        """
        n = len(queries.centre)
        tol = np.broadcast_to(np.asarray(tol, dtype=float), (n,))
        if n == 0:
            return out
        first = self.nearest(queries.centre, _FIRST_K)
        self._leaves(queries, np.repeat(np.arange(n), first.shape[1]), first.ravel(), out, tol, boxes=False)
        cap = max(_BRANCH, BLOCK_ELEMENTS // 64)
        top = self.top                                        # every query against every node of this level
        m = len(self.levels[top])
        rows = max(1, cap // m)
        # pieces of queries, their pairs made when taken
        stack: list[int | tuple[int, IntArray, IntArray]] = [r for r in range(0, n, rows)[::-1]]
        last = len(self.levels) - 1
        while stack:
            item = stack.pop()
            if isinstance(item, int):
                q = np.arange(item, min(item + rows, n))
                k, q, node = top, np.repeat(q, m), np.tile(np.arange(m), q.size)
            else:
                k, q, node = item
            box = self.levels[k][node]
            keep = self._bound(queries, q, box) < out[q] - tol[q]
            q, node = q[keep], node[keep]
            if q.size == 0:
                continue
            if k == last:
                j = (node[:, None] * _LEAF_TRIANGLES + np.arange(_LEAF_TRIANGLES)).ravel()
                real = np.flatnonzero(j < self.n)
                self._leaves(queries, np.repeat(q, _LEAF_TRIANGLES)[real], j[real], out, tol, boxes=True)
                continue
            q = np.repeat(q, _BRANCH)
            node = (node[:, None] * _BRANCH + np.arange(_BRANCH)).ravel()
            for r in range(0, q.size, cap)[::-1]:              # bounded pieces; the nearest-first order is kept
                stack.append((k + 1, q[r:r + cap], node[r:r + cap]))
        return out

    @staticmethod
    def _bound(queries: _Queries, q: np.ndarray, box: np.ndarray) -> np.ndarray:
        """Lower bound of the distance from the queries ``q`` to anything in ``box`` (rows ``(lo, hi)``)."""
        c = queries.centre[q]
        d = c.shape[1]
        g = np.maximum(np.maximum(box[:, :d] - c, c - box[:, d:]), 0.0)
        bound: FloatArray = _norm(g) - queries.reach[q]
        return bound

    def _leaves(self, queries: _Queries, qi: np.ndarray, el: np.ndarray, out: np.ndarray, tol: np.ndarray, *,
                boxes: bool) -> None:
        """Evaluate the pairs ``(qi, el)`` whose bounds are below the query's, in blocks; fold into ``out``."""
        step = max(1, BLOCK_ELEMENTS // max(queries.work, 8))
        lower = queries.lower
        for r in range(0, qi.size, step):
            i, j = qi[r:r + step], el[r:r + step]
            bound = out[i] - tol[i]
            if boxes:
                need = self._bound(queries, i, self.boxes[j]) < bound
                k = np.flatnonzero(need)
                i, j, bound = i[k], j[k], bound[k]
            if lower is not None and i.size:
                k = np.flatnonzero(lower(i, j) < bound)
                i, j = i[k], j[k]
            if i.size:
                np.minimum.at(out, i, queries.evaluate(i, j))


class _Index:
    """k-d trees over the centres of elements with radii (one tree per class of radius): every element that may
    lie within a fixed distance of a query (the rim edges of a height field, against segments in plan view)."""

    def __init__(self, centres: np.ndarray, radii: np.ndarray):
        self.centres, self.radii = centres, radii
        self.groups: list[tuple[np.ndarray, cKDTree, float]] = []
        if len(radii) == 0:
            return
        top = float(radii.max())
        cls = np.full(len(radii), _MAX_CLASSES - 1)
        pos = radii > 0
        if top > 0:
            cls[pos] = np.minimum(np.floor(np.log(top / radii[pos]) / np.log(_RADIUS_CLASS)), _MAX_CLASSES - 1)
        for c in np.unique(cls):
            idx = np.flatnonzero(cls == c)
            self.groups.append((idx, cKDTree(centres[idx], leafsize=_LEAF), float(radii[idx].max())))

    def scan(self, queries: _Queries, out: np.ndarray, *, fixed: float, add: bool = False) -> np.ndarray:
        """Fold ``evaluate(i, j)`` (query numbers ``i``, element numbers ``j``, flat arrays) into ``out``, in place,
        over every element ``j`` whose lower bound ``|centre_i - c_j| - reach_i - r_j`` is below ``fixed`` (all
        centres within ``fixed + reach_i + r_max``, one ball query per class), ``out`` taking the least (with
        ``add``, the sum) of the values; ``centre``, ``reach``, ``evaluate`` and ``work`` are those of ``queries``
        (its ``lower`` is not used)."""
        centre, reach = queries.centre, queries.reach
        for idx, tree, rmax in self.groups:
            todo = np.arange(len(centre))
            radius = fixed + reach + rmax
            counts = tree.query_ball_point(centre[todo], radius, return_length=True)
            ends = np.cumsum(counts)
            start = 0
            while start < todo.size:      # query blocks holding at most BLOCK_ELEMENTS // 8 candidates
                base = ends[start - 1] if start else 0
                stop = max(start + 1, int(np.searchsorted(ends, base + BLOCK_ELEMENTS // 8, side="right")))
                rows = todo[start:stop]
                found = tree.query_ball_point(centre[rows], radius[start:stop], return_sorted=False)
                lens = counts[start:stop]
                if lens.sum():
                    flat = np.fromiter(itertools.chain.from_iterable(found), dtype=np.intp, count=int(lens.sum()))
                    self._fold(queries, np.repeat(rows, lens), idx[flat], out, fixed, add)
                start = stop
        return out

    def _fold(self, queries: _Queries, qi: np.ndarray, el: np.ndarray, out: np.ndarray, fixed: float,
              add: bool) -> None:
        """Evaluate the pairs ``(qi, el)`` whose bounds are below ``fixed``, in blocks; fold into ``out``."""
        centre, reach = queries.centre, queries.reach
        step = max(1, BLOCK_ELEMENTS // max(queries.work, 8))
        for r in range(0, qi.size, step):
            i, j = qi[r:r + step], el[r:r + step]
            k = np.flatnonzero(_norm(self.centres[j] - centre[i]) - reach[i] - self.radii[j] < fixed)
            if k.size:
                (np.add if add else np.minimum).at(out, i[k], queries.evaluate(i[k], j[k]))


_Grid = tuple[float, float, float, int, int, IntArray, IntArray]


def _plan_grid(boxes: np.ndarray) -> _Grid:
    """The plan-view boxes ``(n, 4)`` (``lo, hi``) by cell of a uniform grid, as ``apf.obstacles._kernels.Grid``:
    square cells of the median box's longer side (at least the side giving :data:`_GRID_CELLS` cells a box, and
    doubled while there would be more cells, or listings of boxes, than 16 a box), each cell listing the boxes that
    meet it, so that the triangles holding a point are read from its cell (a DEM's plan view: 0.3 against 1.4 us a
    point for the tree's walk, ``docs/library-facts.md``)."""
    lo, hi = boxes[:, :2], boxes[:, 2:]
    n = len(boxes)
    x0 = lo.min(axis=0)
    extent = np.maximum(hi.max(axis=0) - x0, 1e-300)
    side = max(float(np.median((hi - lo).max(axis=1))), float(np.sqrt(extent.prod() / (_GRID_CELLS * n))))
    while True:
        inv = 1.0 / side
        m = (extent * inv).astype(np.int64) + 1                         # cells along x and y
        first = np.clip(np.floor((lo - x0) * inv), 0, m - 1).astype(np.int64)
        wide, tall = (np.clip(np.floor((hi - x0) * inv), 0, m - 1).astype(np.int64) - first + 1).T
        per = wide * tall
        if per.sum() <= 16 * n + 1024 and m[0] * m[1] <= 16 * n + 1024:
            break
        side *= 2
    box = np.repeat(np.arange(n), per)
    k = np.arange(len(box)) - np.repeat(np.cumsum(per) - per, per)       # the k-th cell of its box
    cell = (first[box, 0] + k // tall[box]) * m[1] + first[box, 1] + k % tall[box]
    order = np.argsort(cell, kind="stable")
    start = np.searchsorted(cell[order], np.arange(m[0] * m[1] + 1)).astype(np.int64)
    return float(x0[0]), float(x0[1]), inv, int(m[0]), int(m[1]), start, box[order].astype(np.int64)


class _Plan:
    """The triangles seen along a direction ``u`` (plan view: the plane across ``u``): which triangles hold a point's
    projection, and the height along ``u`` of each there."""

    def __init__(self, triangles: np.ndarray, basis: np.ndarray, weights: np.ndarray | None = None):
        self.basis = basis                                    # rows e1, e2, u (right-handed: e1 x e2 = u)
        tri = triangles @ basis.T                             # (F, 3, 3)
        a2, ab2, ac2 = tri[:, 0, :2], tri[:, 1, :2] - tri[:, 0, :2], tri[:, 2, :2] - tri[:, 0, :2]
        det = ab2[:, 0] * ac2[:, 1] - ab2[:, 1] * ac2[:, 0]  # its sign is that of n . u
        size2 = np.maximum(_dot(ab2, ab2), _dot(ac2, ac2))
        keep = np.flatnonzero(np.abs(det) > _THIN * size2)    # edge-on triangles hold no point strictly
        w = np.ones(len(tri)) if weights is None else np.asarray(weights, dtype=float)
        a2, ab2, ac2, det, tri, w = a2[keep], ab2[keep], ac2[keep], det[keep], tri[keep], w[keep]
        inv = np.column_stack([ac2[:, 1], -ac2[:, 0], -ab2[:, 1], ab2[:, 0]]) / det[:, None]
        # (F', 10): a, inverse matrix, heights at a, b, c, and the signed weight of a crossing (n . u > 0: +weight)
        self.data = np.column_stack([a2, inv, tri[:, :, 2], np.sign(det) * w])
        # boxes grown by 4e-12 of the largest coordinate: more than the barycentric tolerance (1e-12 of a triangle,
        # whose size is at most twice the largest coordinate) reaches outside a triangle
        self.index = _Tree(np.ascontiguousarray(tri[:, :, :2]), guard=4 * _PLAN_TOL, nearest=False) if len(tri) \
            else None
        if self.index is not None:
            self.data = np.ascontiguousarray(self.data[self.index.order])

    def heights(self, q: np.ndarray) -> np.ndarray:
        """The height along ``u`` of the surface over each plan point ``q`` (``(n, 2)``), the least over the triangles
        holding it (``inf`` over none): those within the barycentric tolerance :data:`_PLAN_TOL`."""
        out = np.full(len(q), np.inf)
        return out if self.index is None else self.index.plan(q, None, self.data, out)

    def crossings(self, points: np.ndarray) -> np.ndarray:
        """The signed crossings of the ray from each point along ``+u``: the sum over the triangles it crosses
        (strictly inside their projection, beyond the point) of their weight, positive where the triangle's normal
        points along ``u`` (the ray leaves through it), negative where against."""
        Q = points @ self.basis.T
        out = np.zeros(len(Q))
        return out if self.index is None else self.index.plan(Q[:, :2], Q[:, 2], self.data, out)


def _edge_keys(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The directed edges ``a b, b c, c a`` of every face as undirected keys ``lo * n + hi`` (``(3 F,)``, ``n`` one
    more than the largest index) and their direction (+1 from ``lo`` to ``hi``, -1 back, 0 for ``a a``)."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    n = np.int64(int(faces.max()) + 1)
    lo, hi = np.minimum(e[:, 0], e[:, 1]), np.maximum(e[:, 0], e[:, 1])
    return lo * n + hi, np.sign(e[:, 1] - e[:, 0])


def components(faces: np.ndarray) -> np.ndarray:
    """The connected piece of each face, ``(F,)`` labels ``0 .. k - 1``: faces sharing an edge are in one piece."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    F = np.asarray(faces, dtype=np.int64)
    keys, _ = _edge_keys(F)
    _, edge = np.unique(keys, return_inverse=True)
    nf, ne = len(F), int(edge.max()) + 1
    graph = coo_matrix((np.ones(3 * nf), (np.tile(np.arange(nf), 3), nf + edge.ravel())), shape=(nf + ne,) * 2)
    labels: IntArray = connected_components(graph, directed=False)[1][:nf]
    return labels


def orient(faces: np.ndarray) -> np.ndarray:
    """The faces turned to agree with their neighbours, ``(F, 3)``: across every edge that two faces share (an edge
    of exactly two faces) one uses it from ``i`` to ``j`` and the other back. Breadth first through each patch of
    faces joined by such edges, a face is reversed when its edge with its parent runs the same way (after the
    parent's own turn); then the patch keeps the orientation most of its faces had. An edge of three faces or more
    (a duplicated face) joins nothing. Patches already consistent are left as they are."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    F = np.asarray(faces, dtype=np.int64)
    keys, sign = _edge_keys(F)
    order = np.argsort(keys, kind="stable")
    _, start, count = np.unique(keys[order], return_index=True, return_counts=True)
    two = start[count == 2]
    e1, e2 = order[two], order[two + 1]                             # the two uses of each edge of two faces
    f1, f2 = e1 % len(F), e2 % len(F)
    keep = f1 != f2
    f1, f2, turn = f1[keep], f2[keep], (sign[e1] == sign[e2])[keep]
    if not turn.any():
        return F
    rel = turn.astype(np.int8) + 1                                  # 1: they agree, 2: one of them must turn
    R = csr_matrix((np.concatenate([rel, rel]), (np.concatenate([f1, f2]), np.concatenate([f2, f1]))),
                   shape=(len(F), len(F)))
    visited = np.zeros(len(F), dtype=bool)
    flip = np.zeros(len(F), dtype=bool)
    for root in np.unique(f1[turn]).tolist():                      # a face of each patch to mend
        if visited[root]:
            continue
        nodes, parent = breadth_first_order(R, root, directed=False, return_predecessors=True)
        visited[nodes] = True
        child = nodes[1:]
        change = np.asarray(R[child, parent[child]]).ravel() == 2
        patch = np.zeros(len(F), dtype=bool)
        for f, p, c in zip(child.tolist(), parent[child].tolist(), change.tolist(), strict=True):
            patch[f] = patch[p] ^ c
        if 2 * patch[nodes].sum() > len(nodes):                    # most faces turned: turn the others instead
            patch[nodes] = ~patch[nodes]
        flip |= patch
    out = F.copy()
    out[flip] = out[flip][:, ::-1]
    return out


def outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The faces of a solid oriented (:func:`orient`) and each piece (:func:`components`) turned so that the volume
    its closed chain (its faces less its weighted fans, :func:`closing_fans`) bounds is positive: its normals
    point out, its winding number is 1 inside it. A shell inside another, or one overlapping it, then adds to the
    solid whatever its winding was (never a cavity)."""
    V = np.asarray(vertices, dtype=float)
    F = orient(faces)
    piece = components(F)
    tri, w, face = closing_fans(V, F)
    owner = piece[face]
    ref = V[F[np.unique(piece, return_index=True)[1], 0]]         # a vertex of each piece: volumes about it

    def six_volumes(t: FloatArray, label: IntArray, weight: FloatArray) -> np.ndarray:
        a, b, c = (t[:, k] - ref[label] for k in range(3))
        return np.bincount(label, weights=weight * _dot(a, _cross(b, c)), minlength=len(ref))

    volume = six_volumes(V[F], piece, np.ones(len(F))) - six_volumes(tri, owner, w)
    turn = (volume < 0)[piece]
    if not turn.any():
        return F
    F = F.copy()
    F[turn] = F[turn][:, ::-1]
    return F


def hole_fractions(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How open each piece of a mesh is: the piece of each face (:func:`components`), ``(F,)``, and per piece the
    area of the fans that close its boundary (:func:`closing_fans`, each triangle counted once) over the area of its
    faces, ``(P,)``: 0 for a closed piece, about 1 for a flat sheet, ``inf`` for a piece of no area. The faces are
    taken as :func:`outward` turns them (a flipped face is no hole)."""
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    piece = components(F)
    chain, rep, _, _ = _net(F)
    tri, _, face = closing_fans(V, chain)

    def area(t: FloatArray) -> FloatArray:
        return 0.5 * _norm(_cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]))

    n = int(piece.max()) + 1
    holes = np.bincount(piece[rep[face]], weights=area(tri), minlength=n)
    total = np.bincount(piece[rep], weights=area(V[chain]), minlength=n)
    with np.errstate(divide="ignore", invalid="ignore"):
        return piece, np.where(total > 0, holes / np.where(total > 0, total, 1.0), np.inf)


def _net(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The faces as a chain with each triangle at most once: per set of three vertices, the net count of its faces
    (those reversed counting -1), kept once with that sign; ``(C, 3)``, and for each the index of one of its faces
    ``(C,)``. Also the rest, the copies taken out (triangles ``(X, 3)`` and weights ``(X,)``, so that the faces are
    the chain plus the weighted rest). A face and its reverse cancel; a face with a repeated vertex is no
    triangle."""
    F = np.asarray(faces, dtype=np.int64)
    S = np.sort(F, axis=1)
    inversions = (F[:, 0] > F[:, 1]).astype(int) + (F[:, 0] > F[:, 2]) + (F[:, 1] > F[:, 2])
    sign = np.where((S[:, 0] == S[:, 1]) | (S[:, 1] == S[:, 2]), 0, 1 - 2 * (inversions % 2))
    n = np.int64(int(F.max()) + 1 if len(F) else 1)
    _, first, inv = np.unique((S[:, 0] * n + S[:, 1]) * n + S[:, 2], return_index=True, return_inverse=True)
    triples = S[first]
    net = np.bincount(inv.ravel(), weights=sign, minlength=len(triples)).astype(np.int64)
    keep = net != 0
    chain = np.where((net[keep] > 0)[:, None], triples[keep], triples[keep][:, [0, 2, 1]])
    more = np.flatnonzero(np.abs(net) > 1)
    return chain, first[keep], triples[more], (net[more] - np.sign(net[more])).astype(float)


def closing_fans(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangles that close the boundary of the faces, ``(K, 3, 3)``, their integer weights ``(K,)`` and for each
    a face whose edge it stands on, ``(K,)`` (an index into ``faces``).

    The boundary is the chain of the edges whose uses do not cancel: an edge ``i j`` used ``p`` times from ``i`` to
    ``j`` and ``q`` times back has multiplicity ``m = p - q`` (1 along a hole or a duplicated face, 2 along a
    flipped one, 0 inside a closed surface). Each connected run of boundary edges of one piece is coned from the
    mean of its vertices ``o``: the triangle ``(o, i, j)`` of weight ``m``. The fans have the faces' boundary, so
    the faces less the weighted fans are a closed chain (every edge's uses cancel), whose winding number is an
    integer off its triangles.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    V, F = np.asarray(vertices, dtype=float), np.asarray(faces, dtype=np.int64)
    none = np.zeros((0, 3, 3)), np.zeros(0), np.zeros(0, dtype=np.int64)
    if len(F) == 0:
        return none
    keys, sign = _edge_keys(F)
    uniq, first, inv = np.unique(keys, return_index=True, return_inverse=True)
    m = np.bincount(inv.ravel(), weights=sign).astype(np.int64)
    open_ = np.flatnonzero(m != 0)
    if open_.size == 0:
        return none
    piece = components(F)
    n = np.int64(int(F.max()) + 1)
    ends = np.column_stack([uniq[open_] // n, uniq[open_] % n])      # lo, hi
    face = first[open_] % len(F)                                     # a face using the edge
    owner = piece[face]
    nodes, node = np.unique((owner[:, None] * n + ends).ravel(), return_inverse=True)
    node = node.reshape(-1, 2)
    graph = coo_matrix((np.ones(len(ends)), (node[:, 0], node[:, 1])), shape=(len(nodes),) * 2)
    runs, run = connected_components(graph, directed=False)
    apex = np.zeros((runs, 3))
    np.add.at(apex, run, V[nodes % n])
    apex /= np.bincount(run, minlength=runs)[:, None]
    tri = np.stack([apex[run[node[:, 0]]], V[ends[:, 0]], V[ends[:, 1]]], axis=1)
    return tri, m[open_].astype(float), face


def solid_angles(triangles: np.ndarray, points: np.ndarray, weights: np.ndarray | None = None) -> FloatArray:
    """The weighted sum over triangles ``(K, 3, 3)`` of their signed solid angles at each point ``(n, 3)``, over
    ``4 pi`` (their generalised winding number), ``(n,)``, by van Oosterom and Strackee's formula
    ``tan(omega / 2) = a . (b x c) / (|a||b||c| + (a . b)|c| + (a . c)|b| + (b . c)|a|)`` (``a, b, c`` the
    vertices less the point), every pair, in blocks. Positive where the point sees the triangle's back (inside a
    solid whose normals ``ab x ac`` point out)."""
    T = np.asarray(triangles, dtype=float)
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    w = np.ones(len(T)) if weights is None else np.asarray(weights, dtype=float)
    out = np.zeros(len(P))
    if len(T) == 0:
        return out
    rows = max(1, BLOCK_ELEMENTS // (_ANGLE_WORK * len(T)))
    for r in range(0, len(P), rows):
        q = P[r:r + rows, None, None, :]
        a, b, c = T[None, :, 0] - q[:, :, 0], T[None, :, 1] - q[:, :, 0], T[None, :, 2] - q[:, :, 0]
        la, lb, lc = _norm(a), _norm(b), _norm(c)
        num = _dot(a, _cross(b, c))
        den = la * lb * lc + _dot(a, b) * lc + _dot(a, c) * lb + _dot(b, c) * la
        out[r:r + rows] = (np.arctan2(num, den) * w).sum(axis=1) / (2 * np.pi)
    return out


def _basis(u: np.ndarray) -> np.ndarray:
    u = u / np.linalg.norm(u)
    e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return np.array([e1, np.cross(u, e1), u])


class TriangleSurface:
    """A surface made of triangles, with exact point and segment distances (see the module docstring).

    Parameters
    ----------
    vertices : array, shape (V, 3)
        Finite coordinates, metres.
    faces : array of int, shape (F, 3)
        Vertex indices of each triangle (F >= 1).
    kind : {"height_field", "closed", "open"}
        ``height_field``: a terrain TIN (every vertical line meets it at most once; below it is negative);
        ``closed``: a solid (inside is negative): the faces turned to agree with their neighbours and to point out
        of each piece (:func:`outward`; :attr:`faces` holds them so), the ``solid`` ones closed by the fans over
        their boundary (:func:`closing_fans`; none for a watertight mesh), inside where the winding number of that
        closed chain is not zero; ``open``: no sides (the signed distance is unsigned).
    solid : array of bool, shape (F,), optional
        ``closed`` only: the faces that bound the solid (default all); the others are a surface beside it (they
        count for the distances, not for the inside).
    oriented : bool
        ``closed`` only: the faces are already as :func:`outward` turns them (its result, or this class's
        :attr:`faces`), so they are not turned again.

    The object is immutable: its arrays are read-only and its attributes cannot be set.

    Raises
    ------
    ArgumentError
        On wrong shapes, non-finite vertices, face indices out of range, no faces, or an unknown kind.
    """

    __slots__ = ("_vertices", "_faces", "_kind", "_T", "_plane", "_tree", "_lo", "_hi", "_plans", "_rim", "_solid",
                 "_fans", "_chain")
    _vertices: FloatArray
    _faces: IntArray
    _kind: str
    _T: FloatArray
    _plane: FloatArray
    _tree: _Tree
    _lo: FloatArray
    _hi: FloatArray
    _plans: list[_Plan] | None
    _rim: tuple[FloatArray, _Index] | None
    _solid: BoolArray
    _fans: tuple[FloatArray, FloatArray, IntArray]
    _chain: tuple[IntArray, FloatArray, FloatArray]

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, *, kind: str = "open",
                 solid: np.ndarray | None = None, oriented: bool = False):
        if kind not in KINDS:
            raise ArgumentError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
        V = np.array(vertices, dtype=float)
        if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0:
            raise ArgumentError(f"vertices must have shape (V, 3), V >= 1, got {V.shape}")
        if not np.all(np.isfinite(V)):
            raise ArgumentError("every vertex coordinate must be finite")
        Fa = np.asarray(faces)
        if Fa.ndim != 2 or Fa.shape[1] != 3 or len(Fa) == 0:
            raise ArgumentError(f"faces must have shape (F, 3), F >= 1, got {Fa.shape}")
        if not np.issubdtype(Fa.dtype, np.integer):
            if not np.all(np.isfinite(Fa)) or not np.array_equal(Fa, np.round(Fa)):
                raise ArgumentError("faces must hold integer vertex indices")
        F = Fa.astype(np.int64)
        if F.min() < 0 or F.max() >= len(V):
            raise ArgumentError(f"face indices must lie in [0, {len(V) - 1}], got [{F.min()}, {F.max()}]")
        mask = np.ones(len(F), dtype=bool) if solid is None else np.asarray(solid)
        if mask.shape != (len(F),) or mask.dtype != bool or (kind != "closed" and solid is not None):
            raise ArgumentError(f"solid must be one bool per face, for a closed surface only, got {mask.shape}")
        mask = mask.copy()
        chain, _, extra, extra_w = _net(F[:0])
        if kind == "closed":
            F = F if oriented else outward(V, F)
            chain, _, extra, extra_w = _net(F[mask])        # the solid faces, a repeated one once
        fans = closing_fans(V, chain)
        for arr in (V, F, mask, chain, extra, extra_w, *fans):
            arr.setflags(write=False)
        s = object.__setattr__
        s(self, "_vertices", V)
        s(self, "_faces", F)
        s(self, "_kind", kind)
        s(self, "_solid", mask)
        s(self, "_fans", fans)
        s(self, "_chain", (chain, V[extra], extra_w))
        used = np.zeros(len(V), dtype=bool)
        used[F.ravel()] = True
        lo, hi = V[used].min(axis=0), V[used].max(axis=0)
        lo.setflags(write=False)
        hi.setflags(write=False)
        s(self, "_lo", lo)
        s(self, "_hi", hi)
        tri = _pieces(self.triangles)
        tree = _Tree(tri)
        T = _pack(tri)
        plane = np.column_stack([T[:, 9:12], _dot(T[:, 9:12], T[:, 0:3])])   # n . x = offset (n = 0 if thin)
        T, plane = np.ascontiguousarray(T[tree.order]), np.ascontiguousarray(plane[tree.order])   # the tree's order
        T.setflags(write=False)
        plane.setflags(write=False)
        s(self, "_T", T)
        s(self, "_plane", plane)
        s(self, "_tree", tree)
        s(self, "_plans", None)
        s(self, "_rim", None)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable")

    def __reduce__(self) -> tuple[Callable[..., TriangleSurface], tuple[FloatArray, IntArray, str, BoolArray | None]]:
        """Pickled as its arrays and kind (the trees are rebuilt)."""
        return _rebuild, (self._vertices, self._faces, self._kind, self._solid if self._kind == "closed" else None)

    def __repr__(self) -> str:
        return f"TriangleSurface({len(self._faces)} faces, {len(self._vertices)} vertices, kind={self._kind!r})"

    # -- the surface ----------------------------------------------------------------------------------------------
    @property
    def vertices(self) -> np.ndarray:
        """``(V, 3)``, read-only."""
        return self._vertices

    @property
    def faces(self) -> np.ndarray:
        """``(F, 3)`` vertex indices, read-only."""
        return self._faces

    @property
    def kind(self) -> str:
        return self._kind

    @property
    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)``, each ``(3,)``: the corners of the box holding every triangle."""
        return self._lo, self._hi

    @property
    def solid(self) -> np.ndarray:
        """``(F,)`` bool, read-only: the faces that bound the solid (all of a closed surface unless told; none of
        another kind)."""
        return self._solid if self._kind == "closed" else np.zeros(len(self._faces), dtype=bool)

    @property
    def fans(self) -> tuple[np.ndarray, np.ndarray]:
        """The triangles that close the solid faces' boundary ``(K, 3, 3)`` and their weights ``(K,)``
        (:func:`closing_fans`; none for a watertight solid or a surface of another kind). Read-only."""
        return self._fans[0], self._fans[1]

    @property
    def triangles(self) -> np.ndarray:
        """``(F + K, 3, 3)``: the triangles the distances are measured to, the faces and the fans."""
        return np.concatenate([self._vertices[self._faces], self._fans[0]])

    # -- distances ------------------------------------------------------------------------------------------------
    def distance(self, points: np.ndarray, tol: float | np.ndarray = 0.0) -> np.ndarray:
        """Exact unsigned distance from each point ``(n, 3)`` to the surface, ``(n,)``.

        With ``tol > 0`` (a number, or one per point): an upper bound at most ``tol`` above the exact distance (the
        distance to a triangle, so a true distance to the surface), found faster where many triangles are nearly as
        close (inside a sphere, far from a small curved mesh).
        """
        p = self._points(points, "points")
        tol = np.asarray(tol, dtype=float)
        if tol.ndim > 1 or (tol.ndim == 1 and tol.shape != (len(p),)) or not np.all(tol >= 0):
            raise ArgumentError(f"tol must be a number >= 0 or one per point, got shape {tol.shape}")
        T, plane = self._T, self._plane
        if not tol.any():                                      # exact: the compiled scan, the same numbers
            return self._tree.points(p, T, plane, np.full(len(p), np.inf))

        def lower(i: IntArray, j: IntArray) -> FloatArray:      # the triangle lies in its plane
            q = plane[j]
            return np.abs(_dot(q[:, :3], p[i]) - q[:, 3])

        def evaluate(i: IntArray, j: IntArray) -> FloatArray:
            return _point_triangle(p[i], T[j])

        return self._tree.scan(_Queries(p, np.zeros(len(p)), evaluate, _POINT_WORK, lower=lower),
                               np.full(len(p), np.inf), tol=tol)

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Exact unsigned least distance between each segment ``a_i b_i`` and the surface, ``(S,)`` (0 where the
        segment meets a triangle; zero-length segments are points)."""
        a, b = self._segments(a, b)
        return self._segment(a, b, self._upper(a), self._upper(b))

    def _upper(self, p: np.ndarray) -> np.ndarray:
        """An upper bound of the distance: to the triangle of the nearest centroid."""
        out = np.empty(len(p))
        for r in range(0, len(p), max(1, BLOCK_ELEMENTS // _POINT_WORK)):
            q = p[r:r + BLOCK_ELEMENTS // _POINT_WORK]
            out[r:r + len(q)] = _point_triangle(q, self._T[self._tree.nearest(q, 1)[:, 0]])
        return out

    def _segment(self, a: np.ndarray, b: np.ndarray, da: np.ndarray, db: np.ndarray) -> np.ndarray:
        return self._tree.segments(a, b, self._T, self._plane, np.minimum(da, db))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance, ``(n,)``: negative below a height field (over its footprint) or inside a closed mesh;
        the distance itself for an open surface."""
        p = self._points(points, "points")
        d = self.distance(p)
        if self._kind == "open":
            return d
        return np.where(self.negative_side(p), -d, d)

    def signed_segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Least signed distance along each segment, where certain: :meth:`segment_distance` when both ends are on
        the positive side and the segment does not meet the surface (nor, for a height field, pass under the rim
        of its footprint): the whole segment is then on the positive side. Elsewhere ``min(0, signed distance of
        the two ends)``, a value ``<= 0`` (not the depth of the segment's deepest point)."""
        a, b = self._segments(a, b)
        da, db = self.distance(a), self.distance(b)
        d = self._segment(a, b, da, db)
        if self._kind == "open":
            return d
        sa, sb = np.where(self.negative_side(a), -da, da), np.where(self.negative_side(b), -db, db)
        ok = (d > 0) & (sa > 0) & (sb > 0)
        if self._kind == "height_field" and ok.any():
            k = np.flatnonzero(ok)
            ok[k[self._under_rim(a[k], b[k])]] = False
        return np.where(ok, d, np.minimum(0.0, np.minimum(sa, sb)))

    def height(self, xy: np.ndarray) -> np.ndarray:
        """The surface's z over each ``(x, y)`` (``(n, 2)`` -> ``(n,)``; ``nan`` outside the plan-view footprint).
        Height fields only."""
        if self._kind != "height_field":
            raise ArgumentError(f"height() is for a height_field surface, this one is {self._kind!r}")
        q = np.asarray(xy, dtype=float)
        if q.ndim != 2 or q.shape[1] != 2:
            raise ArgumentError(f"xy must have shape (n, 2), got {q.shape}")
        h = self._plan_list()[0].heights(q)
        return np.where(np.isfinite(h), h, np.nan)

    # -- helpers --------------------------------------------------------------------------------------------------
    @staticmethod
    def _points(x: np.ndarray, name: str) -> np.ndarray:
        p = np.asarray(x, dtype=float)
        if p.ndim == 1 and p.size == 3:
            p = p.reshape(1, 3)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ArgumentError(f"{name} must have shape (n, 3), got {p.shape}")
        return p

    def _segments(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, b = self._points(a, "a"), self._points(b, "b")
        if a.shape != b.shape:
            raise ArgumentError(f"a and b must have the same shape, got {a.shape} and {b.shape}")
        return a, b

    def _plan_list(self) -> list[_Plan]:
        """Height field: the plan view from above. Closed: the chain of the solid faces (each triangle once,
        :func:`_net`) less the weighted fans, seen along each of :data:`_RAYS`."""
        if self._plans is None:
            if self._kind == "height_field":
                plans = [_Plan(self._vertices[self._faces], np.eye(3))]
            else:
                tri, w, _ = self._fans
                faces = self._chain[0]
                chain = np.concatenate([self._vertices[faces], tri])
                weights = np.concatenate([np.ones(len(faces)), -w])
                plans = [_Plan(chain, _basis(u), weights) for u in _RAYS]
            object.__setattr__(self, "_plans", plans)
        assert self._plans is not None          # set just above
        return self._plans

    def negative_side(self, points: np.ndarray) -> np.ndarray:
        """Whether each point ``(n, 3)`` is on the negative side: below a height field (over its footprint), inside
        a closed surface (the winding number of its closed chain is not 0); never for an open surface.
        ``(n,)`` bool."""
        p = self._points(points, "points")
        if self._kind == "open":
            return np.zeros(len(p), dtype=bool)
        if self._kind == "height_field":
            h = self._plan_list()[0].heights(p[:, :2])
            below: BoolArray = np.isfinite(h) & (p[:, 2] < h)      # outside the footprint (h = inf): above
            return below
        inside: BoolArray = self._closed_winding(p) != 0
        return inside

    def _closed_winding(self, p: np.ndarray) -> FloatArray:
        """The winding number of the closed chain (solid faces less the weighted fans) at each point, ``(n,)``: an
        integer, the signed crossings of a ray, the median of three rays; 0 outside the bounding box."""
        out = np.zeros(len(p))
        box = np.flatnonzero(np.all((p >= self._lo) & (p <= self._hi), axis=1))
        if box.size:
            out[box] = np.median([plan.crossings(p[box]) for plan in self._plan_list()], axis=0)
        return out

    def winding_number(self, points: np.ndarray) -> np.ndarray:
        """The generalised winding number of the solid faces as given at each point ``(n, 3)``, ``(n,)``: the sum
        of their signed solid angles over ``4 pi`` (1 inside a closed surface whose normals point out, -1 if they
        point in, 2 where two shells overlap, near 1/2 across a hole), computed as the integer winding number of
        the closed chain plus the solid angles of the fans (:func:`solid_angles`): the same number, exact up to
        rounding, at the cost of the inside test and the fans. Closed surfaces only; undefined on the faces."""
        if self._kind != "closed":
            raise ArgumentError(f"winding_number() is for a closed surface, this one is {self._kind!r}")
        p = self._points(points, "points")
        tri, w, _ = self._fans
        _, rest, rest_w = self._chain
        return self._closed_winding(p) + solid_angles(tri, p, w) + solid_angles(rest, p, rest_w)

    def _rim_index(self) -> tuple[np.ndarray, _Index]:
        """The footprint's boundary edges (edges of one triangle), ``(E, 2, 3)``, and their 2-D index."""
        if self._rim is None:
            e = np.sort(np.concatenate([self._faces[:, [0, 1]], self._faces[:, [1, 2]], self._faces[:, [2, 0]]]),
                        axis=1)
            n = np.int64(len(self._vertices))
            keys, count = np.unique(e[:, 0].astype(np.int64) * n + e[:, 1], return_counts=True)  # 1-D: fast
            once = keys[count == 1]
            ends = self._vertices[np.column_stack([once // n, once % n])]   # (E, 2, 3)
            mid = 0.5 * (ends[:, 0, :2] + ends[:, 1, :2])
            half = 0.5 * np.linalg.norm(ends[:, 1, :2] - ends[:, 0, :2], axis=1)
            object.__setattr__(self, "_rim", (ends, _Index(mid, half * (1 + 1e-9) + 1e-12)))
        assert self._rim is not None            # set just above
        return self._rim

    def _under_rim(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each segment crosses, in plan view, a boundary edge of the footprint below that edge."""
        ends, index = self._rim_index()
        if len(ends) == 0:
            return np.zeros(len(a), dtype=bool)
        d = b - a

        def evaluate(i: IntArray, j: IntArray) -> FloatArray:
            p, r = a[i], d[i]
            q, u = ends[j, 0], ends[j, 1] - ends[j, 0]
            rxu = r[:, 0] * u[:, 1] - r[:, 1] * u[:, 0]
            qp = q[:, :2] - p[:, :2]
            with np.errstate(divide="ignore", invalid="ignore"):
                s = (qp[:, 0] * u[:, 1] - qp[:, 1] * u[:, 0]) / rxu
                t = (qp[:, 0] * r[:, 1] - qp[:, 1] * r[:, 0]) / rxu
            hit = (rxu != 0) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
            below = p[:, 2] + s * r[:, 2] < q[:, 2] + t * u[:, 2]
            crossed: FloatArray = (hit & below).astype(float)
            return crossed

        mid = 0.5 * (a[:, :2] + b[:, :2])
        reach = 0.5 * np.linalg.norm(d[:, :2], axis=1)
        return index.scan(_Queries(mid, reach, evaluate, _RIM_WORK), np.zeros(len(a)), fixed=0.0, add=True) > 0


def _rebuild(vertices: np.ndarray, faces: np.ndarray, kind: str, solid: np.ndarray | None = None) -> TriangleSurface:
    return TriangleSurface(vertices, faces, kind=kind, solid=solid, oriented=True)   # its faces, already turned


class _Surfaced(Protocol):
    """An obstacle that is a :class:`TriangleSurface` grown by a margin (what :class:`SurfaceDistances` reads)."""

    @property
    def surface(self) -> TriangleSurface: ...
    @property
    def margin(self) -> float: ...


class SurfaceDistances:
    """The exact distances of an obstacle that is a :class:`TriangleSurface` (attribute ``surface``) grown by its
    ``margin`` (0 unless inflated): the protocol's ``distance`` and ``segment_distance`` for terrain and meshes."""

    @classmethod
    def distance(cls, items: Sequence[_Surfaced], points: np.ndarray) -> np.ndarray:
        """Signed distance to the nearest of ``items`` (negative below a terrain or inside a solid mesh)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        out = np.full(len(P), np.inf)
        for o in items:
            out = np.minimum(out, np.asarray(o.surface.signed_distance(P), dtype=float) - o.margin)
        return out

    @classmethod
    def segment_distance(cls, items: Sequence[_Surfaced], a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Least signed distance along each segment (exact where >= 0; <= 0 where it reaches a surface)."""
        a, b = np.atleast_2d(np.asarray(a, dtype=float)), np.atleast_2d(np.asarray(b, dtype=float))
        out = np.full(len(a), np.inf)
        for o in items:
            out = np.minimum(out, np.asarray(o.surface.signed_segment_distance(a, b), dtype=float) - o.margin)
        return out
