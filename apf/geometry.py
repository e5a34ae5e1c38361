"""Exact geometry of axis-aligned boxes: the ground truth for every clearance optplan reports.

Distances are Euclidean, metres. The *signed* distance is positive outside a box, zero on its surface and
minus the depth (distance to the nearest face) inside. All functions are vectorised over points, segments and
boxes, and work in 2-D and 3-D alike.
"""

from __future__ import annotations

import numpy as np

__all__ = ["path_length", "point_box_distance", "segment_box_distance", "polyline_clearance", "path_min_clearance",
           "path_collides", "inside_bounds"]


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
    p = np.asarray(points, dtype=float)[:, None, :]
    lo = np.asarray(lo, dtype=float)[None]
    hi = np.asarray(hi, dtype=float)[None]
    below, above = lo - p, p - hi                       # > 0 where the point is outside that face
    outside = np.sqrt(np.sum(np.maximum(np.maximum(below, above), 0.0) ** 2, axis=-1))
    depth = np.min(np.minimum(-below, -above), axis=-1)  # > 0 inside: distance to the nearest face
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
    A = a[:, None, :]                       # (S, 1, d)
    V = (b - a)[:, None, :]                 # (S, 1, d)
    L, H = lo[None], hi[None]               # (1, M, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = (L - A) / V                  # plane crossings, (S, M, d)
        t_hi = (H - A) / V
        # kinks inside: face distances f_j(t) = c_j + s_j t are equal pairwise
        c = np.concatenate([A - L, H - A], axis=-1)          # (S, M, 2d)
        s = np.concatenate([V + 0 * L, -V + 0 * H], axis=-1)
        dc = c[..., :, None] - c[..., None, :]
        ds = s[..., :, None] - s[..., None, :]
        t_kink = (-dc / ds).reshape(S, M, -1)
    crossings = np.concatenate([t_lo, t_hi], axis=-1)
    ends = np.broadcast_to(np.array([0.0, 1.0]), (S, M, 2))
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
    kinks = np.clip(np.nan_to_num(t_kink, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
    cand = np.concatenate([breaks, t_star, kinks], axis=-1)               # (S, M, K')
    P = A[..., None, :] + cand[..., None] * V[..., None, :]              # (S, M, K', d)
    below, above = L[..., None, :] - P, P - H[..., None, :]
    outside = np.sqrt(np.sum(np.maximum(np.maximum(below, above), 0.0) ** 2, axis=-1))
    depth = np.min(np.minimum(-below, -above), axis=-1)
    return np.min(np.where(depth > 0, -depth, outside), axis=-1)


def polyline_clearance(path: np.ndarray, lo: np.ndarray, hi: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Minimum signed distance of each segment of a polyline to the nearest box, shape ``(n - 1,)``.

    A single point (``n == 1``) gives its point distance, shape ``(1,)``. No boxes give ``inf``.
    """
    path = np.atleast_2d(np.asarray(path, dtype=float))
    lo = np.asarray(lo, dtype=float).reshape(-1, path.shape[1])
    hi = np.asarray(hi, dtype=float).reshape(-1, path.shape[1])
    if lo.shape[0] == 0:
        return np.full(max(len(path) - 1, 1), np.inf)
    if len(path) == 1:
        return point_box_distance(path, lo, hi).min(axis=1)
    out = np.empty(len(path) - 1)
    for i in range(0, len(path) - 1, chunk):   # bounded memory: (chunk, M, ~50) candidates at a time
        j = min(i + chunk, len(path) - 1)
        out[i:j] = segment_box_distance(path[i:j], path[i + 1:j + 1], lo, hi).min(axis=1)
    return out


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
    lo = np.asarray(lo, dtype=float).reshape(-1, path.shape[1])
    hi = np.asarray(hi, dtype=float).reshape(-1, path.shape[1])
    if lo.shape[0] == 0 or len(path) < 3:
        seg = polyline_clearance(path, lo, hi)
        i = int(np.argmin(seg))
        return (float(seg[i]), i) if return_index else float(seg[i])
    d = point_box_distance(path, lo, hi).min(axis=1)
    lb = 0.5 * (d[:-1] + d[1:] - np.linalg.norm(np.diff(path, axis=0), axis=1))
    cand = np.flatnonzero(lb <= float(d.min()) + 1e-9)
    best, where = np.inf, int(cand[0])
    for k in range(0, len(cand), 256):   # bounded memory, as in polyline_clearance
        idx = cand[k:k + 256]
        seg = segment_box_distance(path[idx], path[idx + 1], lo, hi).min(axis=1)
        j = int(np.argmin(seg))
        if seg[j] < best:
            best, where = float(seg[j]), int(idx[j])
    return (best, where) if return_index else best


def path_collides(path: np.ndarray, lo: np.ndarray, hi: np.ndarray, clearance: float = 0.0,
                  tol: float = 0.0) -> bool:
    """True when some segment of the polyline comes closer than ``clearance - tol`` to a box."""
    return path_min_clearance(path, lo, hi) < clearance - tol


def inside_bounds(points: np.ndarray, bounds_min: np.ndarray, bounds_max: np.ndarray, tol: float = 1e-9) -> bool:
    """True when every point lies inside the workspace bounds (within ``tol`` metres)."""
    p = np.atleast_2d(points)
    return bool(np.all(p >= bounds_min - tol) and np.all(p <= bounds_max + tol))
