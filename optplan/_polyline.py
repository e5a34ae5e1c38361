"""Polyline helpers shared by the stages: Ramer-Douglas-Peucker simplification."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from optplan.errors import InputError

__all__ = ["simplify_polyline"]


def simplify_polyline(points: np.ndarray, tolerance: float,
                      chord_ok: Callable[[int, int], bool] | None = None) -> np.ndarray:
    """Indices of the points of a polyline kept by Ramer-Douglas-Peucker (first and last always).

    The chord from point ``i`` to point ``j`` replaces the points between them when every one lies within
    ``tolerance`` of the chord (distance to the segment, in the points' units) *and* ``chord_ok(i, j)`` holds;
    otherwise the run is split at the point farthest from the chord and both halves are simplified the same way.

    Parameters
    ----------
    points : array, shape (n, d)
        The polyline, any dimension ``d``.
    tolerance : float
        Largest distance of a dropped point from its chord, >= 0 (same units as ``points``).
    chord_ok : callable ``(i, j) -> bool``, optional
        Extra test of the chord from ``points[i]`` to ``points[j]`` (for example that it keeps a clearance);
        called only for chords within the tolerance. Default: every such chord is accepted (plain RDP).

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
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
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
        if dev[k] <= tolerance and (chord_ok is None or chord_ok(i, j)):
            continue
        m = i + 1 + k
        keep[m] = True
        stack += [(i, m), (m, j)]
    return np.flatnonzero(keep)
