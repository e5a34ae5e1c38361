"""Shortening a planner's path in the exact free space, before smoothing.

Problem: given a polyline from start to goal whose segments keep the clearance (exact geometry), find a shorter one
in the same free space with the same end points: ideally the locally shortest (taut) path of its homotopy class.

Method, every change certified by the exact segment test (:meth:`optplan.planners._core.Evaluator.keeps`) at the
clearance plus ``margin`` of it, so the path keeps the clearance after every step and its length never grows (the
margin leaves the smoother room: its field constraint cannot hold a path that touches the clearance at every corner,
and such a path made IPOPT report infeasibility after a minute of densifying. It also leaves minimum snap room: a
jerk-limited trajectory cannot turn tightly round a corner at speed: on px4-default a margin of 20 % gave paper-2d a
flight of 7.08 s, 50 % one of 5.26 s (TOPP-RA's retiming of that path without a jerk limit: 3.53 s), for a median
path over the standard suite 1.018 instead of 1.009 times the shortest reference):

1. Dropping every vertex whose neighbours see each other (even and odd vertices in turn: cheap tests of short
   segments that thin a walk of thousands of small steps), then greedy shortcuts (:func:`_shortcut`): from each
   kept point jump to the farthest later point in straight sight, every pair of points tested in one batch on a
   short path, jumps of 2, 4, 8 ... points on a long one, pass after pass until no point goes. (Long jumps across a
   raw walk over terrain are what costs: on ``scenes/sea-cliff.yaml`` the thinning first takes 0.2 s, the jumps on
   the raw walk of 998 points 6 s.)
2. Levels, coarse to fine, each: subdividing every segment longer than the level's spacing (the points that can
   bend round an obstacle; ``first_pieces`` pieces of the path's length at the first level, twice as many at each
   next, never finer than half the clearance), then sweeps of vertex moves; after the last level, the greedy
   shortcuts again drop the points left on straight stretches. A move takes vertex ``p_k`` towards its projection
   ``q_k`` on the chord ``p_{k-1} p_{k+1}``: ``|p_{k-1} - x| + |x - p_{k+1}|`` is convex in ``x`` and least at
   ``q_k``, so every point ``p_k + alpha (q_k - p_k)`` with ``0 < alpha <= 1`` is shorter. Of ``alpha`` in
   ``1, 1/2, 1/4, 1/8``, then in 3-D of the move's vertical part alone (a vertex held by a pillar can still level
   out), the first candidate that shortens the path and keeps the clearance on both of its segments is taken.
   Vertices of even and of odd index move in turn (they share no segment, so each half moves as one batch). A convex
   combination of points in the bounds stays in them.
3. A level's sweeps stop when a pair of them gains less than ``tolerance`` of the length (coarse levels converge in
   few sweeps and hand the fine ones a nearly taut path: the moves smooth like a Laplacian, slowly on fine points).

The result is a taut path up to the subdivision's chord error: it touches the clearance plus the margin at the obstacles
it wraps.
"""

from __future__ import annotations

import copy

import numpy as np

from optplan.planners._core import Evaluator
from optplan.planners.settings import ShortenSettings

__all__ = ["shorten"]

_STEPS = tuple(0.5 ** k for k in range(4))
"""Fractions ``alpha`` of a vertex's move to its chord that are tried, largest first."""

_ALL_PAIRS = 256
"""Up to this many segments every pair of points is tested for a shortcut (a path of up to 23 points); above, the
jumps of :func:`_jumps` double (a walk of hundreds of small steps)."""

_VERTICAL = np.array([0.0, 0.0, 1.0])
"""In 3-D the move's vertical part alone is tried too: a vertex held by a pillar can still level out."""


def _length(path: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def _subdivide(path: np.ndarray, spacing: float) -> np.ndarray:
    """Insert evenly spaced points so that no segment is longer than ``spacing``."""
    pieces = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        t = np.arange(1, k + 1)[:, None] / k
        pieces.append(a + t * (b - a))
    return np.vstack(pieces)


def _sweep(ev: Evaluator, path: np.ndarray, clear: np.ndarray, parity: int) -> float:
    """Move the interior vertices of index ``parity (mod 2)`` towards their chords (step 2); ``path`` and its
    points' exact clearances ``clear`` in place. Returns the metres the path got shorter."""
    k = np.arange(1 + (parity + 1) % 2, len(path) - 1, 2)
    a, b, p = path[k - 1], path[k + 1], path[k]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    here = np.linalg.norm(p - a, axis=1) + np.linalg.norm(b - p, axis=1)
    todo = np.flatnonzero(here - np.linalg.norm(ab, axis=1) > 1e-9)
    if todo.size == 0:
        return 0.0
    move = a[todo] + t[todo, None] * ab[todo] - p[todo]
    moves = np.stack([move] + ([move * _VERTICAL] if path.shape[1] == 3 else []))           # (directions, T, d)
    # every direction and fraction of every vertex's move at once: rows (direction, fraction, vertex)
    n = moves.shape[0] * len(_STEPS)
    m = np.tile(todo, n)
    x = p[m] + (np.asarray(_STEPS)[None, :, None, None] * moves[:, None]).reshape(-1, path.shape[1])
    dx = ev.point_clearance(x)
    shorter = np.linalg.norm(x - a[m], axis=1) + np.linalg.norm(b[m] - x, axis=1) < here[m] - 1e-12
    ok = (dx >= ev.clearance) & shorter
    if ok.any():
        j = np.flatnonzero(ok)
        da, db = clear[k[m[j]] - 1], clear[k[m[j]] + 1]
        both = ev.keeps(np.vstack([a[m[j]], x[j]]), np.vstack([x[j], b[m[j]]]), np.concatenate([da, dx[j]]),
                        np.concatenate([dx[j], db]))
        ok[j] = both.reshape(2, -1).all(axis=0)
    ok = ok.reshape(n, todo.size)
    moved = ok.any(axis=0)
    rows = np.argmax(ok, axis=0)[moved] * todo.size + np.flatnonzero(moved)   # the first candidate that keeps
    before = _length(path)
    path[k[todo[moved]]] = x[rows]
    clear[k[todo[moved]]] = dx[rows]
    return before - _length(path)


def _drop(ev: Evaluator, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop interior vertices whose neighbours see each other (even and odd ones in turn, until none is left); the
    points' exact clearances are measured once (a terrain's point distance is the expensive part) and returned with
    the path kept."""
    clear = ev.point_clearance(path)
    while len(path) > 2:
        dropped = False
        for parity in (0, 1):
            k = np.arange(1 + parity, len(path) - 1, 2)
            if k.size == 0:
                continue
            gone = k[ev.keeps(path[k - 1], path[k + 1], clear[k - 1], clear[k + 1])]
            if gone.size:
                path, clear = np.delete(path, gone, axis=0), np.delete(clear, gone)
                dropped = True
        if not dropped:
            break
    return path, clear


def _jumps(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The segments :func:`_shortcut` tests on a path of ``n`` points: every pair ``(i, j)`` with ``j >= i + 2``
    while there are at most :data:`_ALL_PAIRS` of them, else ``j = i + 2, i + 4, i + 8, ...`` (and the last point)."""
    if n * (n - 1) // 2 <= _ALL_PAIRS:
        i, j = np.triu_indices(n, 2)
        return i, j
    offsets = 1 << np.arange(1, max(2, int(np.ceil(np.log2(n)))) + 1)
    i = np.repeat(np.arange(n - 2), len(offsets))
    j = np.minimum(i + np.tile(offsets, n - 2), n - 1)
    keep = np.r_[True, (i[1:] != i[:-1]) | (j[1:] != j[:-1])]
    return i[keep], j[keep]


def _shortcut(ev: Evaluator, path: np.ndarray, clear: np.ndarray) -> np.ndarray:
    """Greedy shortcuts in straight sight: from each kept point jump to the farthest later point of :func:`_jumps`
    whose segment keeps what the judge asks (the next point when none does), repeated until no point goes. All the
    segments of a pass are tested in one batch (:meth:`Evaluator.keeps`), a pass per halving of the path at worst;
    ``clear``: the points' exact clearances, known to the caller (a terrain's point distance is the expensive part).
    A straight segment is never longer than the part of the path it replaces."""
    while len(path) > 2:
        i, j = _jumps(len(path))
        ok = ev.keeps(path[i], path[j], clear[i], clear[j])
        reach = np.arange(1, len(path) + 1)                      # the next point, by default
        np.maximum.at(reach, i[ok], j[ok])
        kept, k = [0], 0
        while k < len(path) - 1:
            k = int(reach[k])
            kept.append(k)
        if len(kept) == len(path):
            break
        path, clear = path[kept], clear[kept]
    return path


def shorten(ev: Evaluator, path: np.ndarray, settings: ShortenSettings) -> np.ndarray:
    """The path shortened by the method of the module docstring.

    Parameters
    ----------
    ev : Evaluator
        The scene's exact geometry (and what the judge asks of the ground).
    path : array, shape (n, d)
        A path whose segments keep the clearance; its first and last points are kept.
    settings : ShortenSettings
    """
    s = settings
    ev = copy.copy(ev)
    ev.clearance *= 1.0 + s.margin          # the clearance every change keeps: room for the smoother
    work = _shortcut(ev, *_drop(ev, np.asarray(path, dtype=float)))
    if not s.levels:
        return work
    length = _length(work)
    for level in range(s.levels):
        work = _subdivide(work, max(0.5 * ev.clearance, length / (s.first_pieces << level)))
        clear = ev.point_clearance(work)
        for _ in range(s.sweeps):
            if _sweep(ev, work, clear, 0) + _sweep(ev, work, clear, 1) < s.tolerance * length:
                break
    return _shortcut(ev, work, clear)
