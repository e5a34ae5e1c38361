"""Polyline helpers shared by the stages: Ramer-Douglas-Peucker simplification."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from optplan.errors import InputError

__all__ = ["simplify_polyline"]


def simplify_polyline(points: np.ndarray, tolerance: float,
                      chords_ok: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Indices of the points of a polyline kept by Ramer-Douglas-Peucker (first and last always).

    The chord from point ``i`` to point ``j`` replaces the points between them when every one lies within
    ``tolerance`` of the chord (distance to the segment, in the points' units) *and* ``chords_ok`` passes it;
    otherwise the run is split at the point farthest from the chord and both halves are simplified the same way.
    Each run's outcome depends on that run alone, so the runs are taken a level of the recursion at a time and the
    chords of a level tested together (one call of ``chords_ok``).

    Parameters
    ----------
    points : array, shape (n, d)
        The polyline, any dimension ``d``.
    tolerance : float
        Largest distance of a dropped point from its chord, >= 0 (same units as ``points``).
    chords_ok : callable ``(i, j) -> bool array``, optional
        Extra test of the chords from ``points[i[k]]`` to ``points[j[k]]`` (for example that they keep a
        clearance), integer arrays in, one bool per chord out; called only for chords within the tolerance.
        Default: every such chord is accepted (plain RDP).

    Returns
    -------
    numpy.ndarray of int
        Ascending indices into ``points``.

    Raises
    ------
    InputError
        When ``points`` is not a 2-D array or ``tolerance`` is not a finite number >= 0.
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2:
        raise InputError("simplify_polyline", "points", list(points.shape), "expected an (n, d) array")
    if isinstance(tolerance, bool) or not isinstance(tolerance, int | float) or not (
            math.isfinite(tolerance) and tolerance >= 0):
        raise InputError("simplify_polyline", "tolerance", tolerance, "expected a finite distance >= 0")
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=int)
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    level = [(0, n - 1)]
    while level:
        runs = [(i, j, *_farthest(points, i, j)) for i, j in level if j - i >= 2]
        near = [r for r in runs if r[3] <= tolerance]
        passed = np.ones(len(near), dtype=bool)
        if chords_ok is not None and near:
            passed = np.asarray(chords_ok(np.array([r[0] for r in near]), np.array([r[1] for r in near])), dtype=bool)
        accepted = {(r[0], r[1]) for r, ok in zip(near, passed, strict=True) if ok}
        level = []
        for i, j, m, _ in runs:
            if (i, j) not in accepted:
                keep[m] = True
                level += [(i, m), (m, j)]
    return np.flatnonzero(keep)


def _farthest(points: np.ndarray, i: int, j: int) -> tuple[int, float]:
    """The point between ``i`` and ``j`` farthest from their chord, and its distance."""
    a, b = points[i], points[j]
    mid = points[i + 1:j]
    ab = b - a
    L2 = float(ab @ ab)
    if L2 > 0:
        s = np.clip((mid - a) @ ab / L2, 0.0, 1.0)
        dev = np.linalg.norm(mid - (a + s[:, None] * ab), axis=1)
    else:
        dev = np.linalg.norm(mid - a, axis=1)
    k = int(np.argmax(dev))
    return i + 1 + k, float(dev[k])
