"""Exact geometry of axis-aligned boxes: the ground truth for every clearance optplan reports.

Distances are Euclidean, metres. The *signed* distance is positive outside a box, zero on its surface and
minus the depth (distance to the nearest face) inside. All functions are vectorised over points, segments and
boxes, and work in 2-D and 3-D alike.

Memory is bounded: every (points x boxes) computation runs in blocks of at most :data:`BLOCK_ELEMENTS` array
elements. The nearest-box queries (:func:`nearest_box_distance`, :func:`nearest_segment_box_distance`, and through
them :func:`polyline_clearance` and :func:`path_min_clearance`) touch only the boxes near each query: a k-d tree on
the box centres in the horizontal plane proposes the ``k`` nearest, and a query is settled once no other box can be
nearer (a box's points lie horizontally within its horizontal half-diagonal of its centre), ``k`` growing until it
is. The answers are the same numbers as the dense ``(n, M)`` arrays' row minima.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, overload

import numpy as np

from apf._types import FloatArray

__all__ = ["path_length", "point_box_distance", "segment_box_distance", "nearest_box_distance",
           "nearest_segment_box_distance", "polyline_clearance", "path_min_clearance", "path_collides",
           "inside_bounds", "paired_segment_box_gap", "BLOCK_ELEMENTS"]

BLOCK_ELEMENTS = 1 << 22
"""Most array elements (pairs times the per-pair work) one block of a distance computation holds."""

_SEGMENT_WORK = 160
"""Array elements per (segment, box) pair and dimension in :func:`_segment_pairs` (about 50 candidates x d ...)."""

_DENSE_WORK = 24 * 160 * 3
"""The nearest box is found by a dense pass over all boxes while their count times the work per pair is at most
this and they are at most 256 (24 boxes for segments, 256 for points), and for boxes far larger than the rest."""


def path_length(path: np.ndarray) -> float:
    """Length of a polyline ``(n, d)``, metres (0 for fewer than two points)."""
    path = np.asarray(path, dtype=float)
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0


def point_box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance from each point to each box.

    Parameters
    ----------
    points : array, shape (n, d)
    lo, hi : array, shape (M, d)
        Box corners.

    Returns
    -------
    array, shape (n, M)
    """
    p = np.asarray(points, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    out = np.empty((len(p), len(lo)))
    rows = max(1, BLOCK_ELEMENTS // max(1, lo.size))
    for i in range(0, len(p), rows):
        out[i:i + rows] = _point_pairs(p[i:i + rows, None, :], lo[None], hi[None])
    return out


def _point_pairs(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance of points to boxes, all arrays broadcast against each other over their leading axes
    (the last axis is the dimension)."""
    below, above = lo - p, p - hi                       # > 0 where the point is outside that face
    outside = np.sqrt(np.sum(np.maximum(np.maximum(below, above), 0.0) ** 2, axis=-1))
    depth: FloatArray = np.min(np.minimum(-below, -above), axis=-1)  # > 0 inside: distance to the nearest face
    return np.where(depth > 0, -depth, outside)


def segment_box_distance(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Exact minimum signed distance from each segment ``a_i b_i`` to each box.

    The signed distance to a convex set is convex, so along a segment ``p(t) = a + t (b - a)`` it is a convex
    function of ``t`` that is piecewise quadratic outside the box (pieces delimited by the crossings of the
    face planes) and piecewise linear inside (pieces delimited by where two face distances are equal). Its
    minimum over ``[0, 1]`` is therefore attained at an endpoint, a plane crossing, a kink of the inside part,
    or the stationary point of one outside piece: all are evaluated, the least value is exact.

    Parameters
    ----------
    a, b : array, shape (S, d)
        Segment end points.
    lo, hi : array, shape (M, d)

    Returns
    -------
    array, shape (S, M)
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    S, d = a.shape
    M = lo.shape[0]
    if S == 0 or M == 0:
        return np.full((S, M), np.inf)
    out = np.empty((S, M))
    rows = max(1, BLOCK_ELEMENTS // (_SEGMENT_WORK * M * d))
    for i in range(0, S, rows):
        out[i:i + rows] = _segment_pairs(a[i:i + rows, None, :], b[i:i + rows, None, :], lo[None], hi[None])
    return out


def _segment_pairs(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray, signed: bool = True) -> np.ndarray:
    """The exact minimum signed distance of segments to boxes (the method of :func:`segment_box_distance`), all
    arrays broadcast against each other over their leading axes (the last axis is the dimension). With
    ``signed=False`` the distance outside only (0 where the segment meets the box), without the kinks inside: a
    segment that enters a box crosses a face plane on the box, a break point where the outside distance is 0."""
    shape = np.broadcast_shapes(a.shape, b.shape, lo.shape, hi.shape)[:-1]
    A = a                                   # (..., d)
    V = b - a
    L, H = lo, hi
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = (L - A) / V                  # plane crossings, (S, M, d)
        t_hi = (H - A) / V
        if signed:   # kinks inside: face distances f_j(t) = c_j + s_j t are equal pairwise
            c = np.concatenate([A - L, H - A], axis=-1)          # (S, M, 2d)
            s = np.concatenate([V + 0 * L, -V + 0 * H], axis=-1)
            dc = c[..., :, None] - c[..., None, :]
            ds = s[..., :, None] - s[..., None, :]
            t_kink = (-dc / ds).reshape(*shape, -1)
    crossings = np.concatenate([t_lo, t_hi], axis=-1)
    ends = np.broadcast_to(np.array([0.0, 1.0]), (*shape, 2))
    breaks = np.sort(np.clip(np.nan_to_num(np.concatenate([ends, crossings], axis=-1), nan=0.0,
                                           posinf=1.0, neginf=0.0), 0.0, 1.0), axis=-1)
    # stationary point of the squared outside distance on each piece between consecutive breaks
    mid = 0.5 * (breaks[..., :-1] + breaks[..., 1:])                     # (S, M, K)
    pm = A[..., None, :] + mid[..., None] * V[..., None, :]              # (S, M, K, d)
    bound = np.where(pm < L[..., None, :], L[..., None, :], np.where(pm > H[..., None, :], H[..., None, :], np.nan))
    active = ~np.isnan(bound)
    Vk = np.broadcast_to(V[..., None, :], pm.shape)
    num = np.sum(np.where(active, Vk * (A[..., None, :] - bound), 0.0), axis=-1)
    den = np.sum(np.where(active, Vk ** 2, 0.0), axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_star = np.where(den > 0, -num / den, mid)
    t_star = np.clip(t_star, breaks[..., :-1], breaks[..., 1:])
    if signed:
        kinks = np.clip(np.nan_to_num(t_kink, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
        cand = np.concatenate([breaks, t_star, kinks], axis=-1)           # (S, M, K')
    else:
        cand = np.concatenate([breaks, t_star], axis=-1)
    P = A[..., None, :] + cand[..., None] * V[..., None, :]              # (S, M, K', d)
    below, above = L[..., None, :] - P, P - H[..., None, :]
    outside = np.sqrt(np.sum(np.maximum(np.maximum(below, above), 0.0) ** 2, axis=-1))
    if not signed:
        gap: FloatArray = np.min(outside, axis=-1)
        return gap
    depth: FloatArray = np.min(np.minimum(-below, -above), axis=-1)
    least: FloatArray = np.min(np.where(depth > 0, -depth, outside), axis=-1)
    return least


def nearest_box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance from each point to the nearest box, shape ``(n,)`` (``inf`` without boxes).

    The same numbers as ``point_box_distance(points, lo, hi).min(axis=1)``, in bounded memory, touching only the
    boxes near each point (see the module docstring).
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    lo, hi = _boxes(lo, hi, p.shape[1])
    return _nearest(p, np.zeros(len(p)), lo, hi, lambda i, j: _point_pairs(p[i], lo[j], hi[j]), p.shape[1])


def nearest_segment_box_distance(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Exact minimum signed distance from each segment ``a_i b_i`` to the nearest box, shape ``(S,)``.

    The same numbers as ``segment_box_distance(a, b, lo, hi).min(axis=1)``, in bounded memory, touching only the
    boxes near each segment (a segment lies within half its length of its midpoint).
    """
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.atleast_2d(np.asarray(b, dtype=float))
    lo, hi = _boxes(lo, hi, a.shape[1])
    return _nearest(0.5 * (a + b), 0.5 * np.linalg.norm(b - a, axis=1), lo, hi,
                    lambda i, j: _segment_pairs(a[i], b[i], lo[j], hi[j]), _SEGMENT_WORK * a.shape[1])


def paired_segment_box_gap(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Exact distance from segment ``a_k b_k`` to box ``[lo_k, hi_k]`` outside it (0 where the segment meets the
    box), row by row, ``(P,)``: the method of :func:`segment_box_distance` without its inside part, in blocks of
    bounded memory."""
    out = np.empty(len(a))
    rows = max(1, BLOCK_ELEMENTS // (_SEGMENT_WORK * a.shape[1]))
    for r in range(0, len(a), rows):
        k = slice(r, r + rows)
        out[k] = _segment_pairs(a[k], b[k], lo[k], hi[k], signed=False)
    return out


def _boxes(lo: np.ndarray, hi: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
    return (np.asarray(lo, dtype=float).reshape(-1, d), np.asarray(hi, dtype=float).reshape(-1, d))


def _nearest(centre: np.ndarray, reach: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             pairs: Callable[[np.ndarray, np.ndarray], np.ndarray], work: int) -> np.ndarray:
    """Least ``pairs(i, j)`` over the boxes ``j`` for each query ``i``, whose points all lie within ``reach_i`` of
    ``centre_i``. ``pairs`` takes broadcastable index arrays and returns signed distances of their shape; ``work``
    is its array elements per pair.

    Boxes much larger than the rest (and all of a few boxes) are taken densely. For the others, box ``j`` with
    centre ``c_j`` and half-diagonal ``h_j``, both in the horizontal plane, is no nearer to query ``i`` than
    ``|centre_i - c_j| - reach_i - h_j`` (horizontal distances: a distance is no less than its horizontal part) when
    that is positive (and can contain a point of the query only when it is not), so once the ``k``-th nearest centre
    is ``reach_i + max_j h_j + max(best_i, 0)`` away, no box beyond the ``k`` nearest can beat ``best_i``. The
    horizontal plane, as obstacles are mostly taller than wide: a 40 m pillar's box reaches 20 m from its centre
    in 3-D, half a metre across.
    """
    n, M = len(centre), len(lo)
    out = np.full(n, np.inf)
    if n == 0 or M == 0:
        return out
    half = 0.5 * np.linalg.norm(hi - lo, axis=1)
    dense = np.ones(M, dtype=bool) if M <= min(256, _DENSE_WORK // work) else half > 4.0 * np.median(half)
    far = np.flatnonzero(dense)
    if far.size:
        rows = max(1, BLOCK_ELEMENTS // (work * far.size))
        for r in range(0, n, rows):
            i = np.arange(r, min(r + rows, n))
            out[i] = pairs(i[:, None], far[None, :]).min(axis=1)
    near = np.flatnonzero(~dense)
    if near.size == 0:
        return out
    from scipy.spatial import cKDTree  # SciPy only for many boxes (half a second to import)

    lo_h, hi_h = lo[near, :2], hi[near, :2]          # horizontal: obstacles are mostly taller than wide
    tree = cKDTree(0.5 * (lo_h + hi_h))
    h_max = float(0.5 * np.linalg.norm(hi_h - lo_h, axis=1).max())
    todo, k = np.arange(n), min(8, near.size)
    while todo.size:
        rows = max(1, BLOCK_ELEMENTS // (work * k))
        left = []
        for r in range(0, todo.size, rows):
            i = todo[r:r + rows]
            dist, j = tree.query(centre[i, :2], k=list(range(1, k + 1)))
            best = pairs(i[:, None], near[j]).min(axis=1)
            settled = (k == near.size) | (dist[:, -1] - reach[i] - h_max >= np.maximum(best, 0.0))
            out[i[settled]] = np.minimum(out[i[settled]], best[settled])
            left.append(i[~settled])
        todo, k = np.concatenate(left), min(4 * k, near.size)
    return out


def polyline_clearance(path: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Minimum signed distance of each segment of a polyline to the nearest box, shape ``(n - 1,)``.

    A single point (``n == 1``) gives its point distance, shape ``(1,)``. No boxes give ``inf``.
    """
    path = np.atleast_2d(np.asarray(path, dtype=float))
    lo, hi = _boxes(lo, hi, path.shape[1])
    if lo.shape[0] == 0:
        return np.full(max(len(path) - 1, 1), np.inf)
    if len(path) == 1:
        return nearest_box_distance(path, lo, hi)
    return nearest_segment_box_distance(path[:-1], path[1:], lo, hi)


@overload
def path_min_clearance(path: np.ndarray, lo: np.ndarray, hi: np.ndarray, *,
                       return_index: Literal[False] = False) -> float: ...
@overload
def path_min_clearance(path: np.ndarray, lo: np.ndarray, hi: np.ndarray, *,
                       return_index: Literal[True]) -> tuple[float, int]: ...
@overload
def path_min_clearance(path: np.ndarray, lo: np.ndarray, hi: np.ndarray, *,
                       return_index: bool = False) -> float | tuple[float, int]: ...
def path_min_clearance(path: np.ndarray, lo: np.ndarray, hi: np.ndarray, *,
                       return_index: bool = False) -> float | tuple[float, int]:
    """Exact minimum distance from a polyline (segments included) to any box, metres (negative: inside).

    The exact segment test runs only on the segments that may hold the minimum: with ``d_i`` the exact point
    distances and ``m = min_i d_i`` (an upper bound of the answer), a segment of length ``L`` whose lower bound
    ``(d_a + d_b - L) / 2`` (the signed distance is 1-Lipschitz) exceeds ``m`` cannot hold it; the segment next to
    the nearest point always passes, so the least value over the tested segments is the exact minimum, the same as
    ``min(polyline_clearance(path, lo, hi))``.

    Parameters
    ----------
    path : array, shape (n, d)
    lo, hi : array, shape (M, d)
    return_index : bool
        Also return the index of a segment (``i``: from ``path[i]`` to ``path[i + 1]``) where the minimum is.
    """
    path = np.atleast_2d(np.asarray(path, dtype=float))
    lo, hi = _boxes(lo, hi, path.shape[1])
    if lo.shape[0] == 0 or len(path) < 3:
        seg = polyline_clearance(path, lo, hi)
        i = int(np.argmin(seg))
        return (float(seg[i]), i) if return_index else float(seg[i])
    d = nearest_box_distance(path, lo, hi)
    lb = 0.5 * (d[:-1] + d[1:] - np.linalg.norm(np.diff(path, axis=0), axis=1))
    cand = np.flatnonzero(lb <= float(d.min()) + 1e-9)
    seg = nearest_segment_box_distance(path[cand], path[cand + 1], lo, hi)
    j = int(np.argmin(seg))
    return (float(seg[j]), int(cand[j])) if return_index else float(seg[j])


def path_collides(path: np.ndarray, lo: np.ndarray, hi: np.ndarray, clearance: float = 0.0,
                  tol: float = 0.0) -> bool:
    """True when some segment of the polyline comes closer than ``clearance - tol`` to a box."""
    return path_min_clearance(path, lo, hi) < clearance - tol


def inside_bounds(points: np.ndarray, bounds_min: np.ndarray, bounds_max: np.ndarray, tol: float = 1e-9) -> bool:
    """True when every point lies inside the workspace bounds (within ``tol`` metres)."""
    p = np.atleast_2d(points)
    return bool(np.all(p >= bounds_min - tol) and np.all(p <= bounds_max + tol))
