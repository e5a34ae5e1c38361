"""Reference lengths: the shortest path known between a scene's start and goal that keeps the clearance.

Problem
-------
Find the polyline of least length from ``scene.start`` to ``scene.goal`` whose every segment keeps
``scene.clearance`` from every obstacle (exact distances) and stays in the flight bounds
(``scene.flight_bounds_min .. scene.bounds_max``; a start or goal below the flight band is joined by its vertical
leg, ``Scene.takeoff_point`` / ``landing_point``): the path a planner's and a smoother's paths are measured against
(``path / reference``, issue 13's acceptance ``smoothed / reference <= 1.05``).

Method
------
1. When the straight segment keeps the clearance, it is the answer.
2. Candidates. OMPL's BIT* (ABIT* or RRT* when BIT* is missing) optimises path length for ``time_s`` seconds,
   once per seed (``runs`` seeds from ``seed``); RRTConnect when BIT* finds nothing. States are valid when they
   keep the clearance (the point test of the OMPL peer, :func:`comparisons.cells.run_ompl`, in the same flight
   bounds); a motion is valid when its segment keeps the clearance by the exact segment test (not by sampled
   states), so every path found is feasible; OMPL's ``simplifyMax`` shortens it with the same checks. Then a
   dense visibility graph: nodes along the edges (the corners in 2-D) of every obstacle's bounding box grown by
   the clearance, inside the ellipsoid of paths up to 1.05 times the best candidate's length, every pair an edge
   when its segment keeps the clearance, searched by A* (edges checked in batches as nodes are expanded). A
   shortest path among convex obstacles bends only at their edges, so the graph finds the way round that
   sampling may miss (in a forest, the gap BIT* did not try). Where the obstacles that may matter have more
   corners than ``max_nodes`` (hundreds of boxes), the graph is sparse: the corners and each edge's point nearest
   the straight line, each node joined to its 96 nearest and to the goal.
3. :func:`shorten` tightens a path in exact geometry: greedy shortcuts (from each kept vertex, the farthest vertex
   it sees), then rounds of moves. A run of 32, 16, ... 1 consecutive vertices slides along a coordinate axis
   (the way its two end segments say the length falls), so that an arc wrapped round a box edge can move along
   the edge as a whole; each vertex moves towards the chord of its two neighbours, along its two segments, or
   along the obstacle surface (the length's descent direction less its component into the nearest obstacle).
   Each move goes to the shortest place tried (a geometric sequence of steps) where its segments stay in the
   flight bounds and keep the clearance. Between levels two vertices are put beside every bend (at the clearance
   from it, then half as far at each level), so that the path can wrap round the rounded edges of the obstacles
   grown by the clearance. A move never lengthens the path and every accepted segment keeps the clearance (the
   exact test, no tolerance), so the result stays feasible. Every candidate gets one level; the shortest, all
   levels.
4. The result is judged by :func:`apf.judge_path` (the exact judge every stage uses); a path the judge rejects is
   reported as such (``judge_ok`` False, ``judge_detail``), never dropped silently.

The segment test is :meth:`apf.obstacles.ObstacleSet.segments_keep` (a segment keeps the clearance when its exact
distance to every obstacle is at least the clearance), which slab-tests the grown bounding boxes first, so that a
single segment (OMPL asks one at a time) is measured only against the obstacles it comes near.

The result is a feasible path, so its length is an upper bound of the true shortest length; the shortening makes it
locally shortest, so it is close to the true one when a candidate found the right way round (a ratio below 1 means
the measured path beat the reference). It is never below the straight-line distance (``straight_m``;
:attr:`Reference.ok` checks it). Terrain's ``ground_clearance`` is left to the judge (the moves keep
``scene.clearance``).

References are cached in ``results/reference_lengths.csv``, keyed by the scene's name and a hash of its content
(:func:`scene_hash`), so that the benchmarks need not recompute them: :func:`reference_for` reads the cache and
computes what is missing. ``python -m comparisons.reference --suite standard paths`` fills it (``--refresh``
recomputes, ``--time-s`` sets BIT*'s budget).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from apf import Scene, judge_path, path_length

__all__ = ["Reference", "CACHE", "shortest_reference", "shorten", "scene_hash", "reference_for", "cached",
           "load_cache", "store", "suite_scenes", "main"]

CACHE = Path(__file__).resolve().parent / "results" / "reference_lengths.csv"
"""The cache of references: one row per scene name and content hash."""

_FIELDS = ("scene", "scene_hash", "length_m", "straight_m", "judge_ok", "judge_detail", "min_clearance_m",
           "method", "time_s", "budget_s", "runs", "seed", "points", "path")
_STEPS = 0.5 ** np.arange(8)          # fractions of a move tried at once: 1, 1/2, ... 1/128
_RUNS = (32, 16, 8, 4, 2, 1)           # lengths of the runs of vertices slid together
_BEND_RAD = 0.05                      # a turn below this is not cut: a polygon of such turns round an arc of radius c
_COS_BEND = float(np.cos(_BEND_RAD))  # is longer than the arc by about c * turn^2 / 12 per vertex


@dataclass(frozen=True)
class Reference:
    """The shortest known path of a scene and how it was found.

    Attributes
    ----------
    scene : str
        The scene's name.
    scene_hash : str
        :func:`scene_hash` of the scene it was computed for.
    length_m : float
        Length of ``path``, metres (``nan`` when no path was found).
    path : numpy.ndarray
        ``(n, d)`` polyline from the start to the goal (empty ``(0, d)`` when none was found).
    method : str
        How it was found: ``"straight line"``, or the winning candidate and what each candidate gave, e.g.
        ``"visibility graph + shorten (ompl-BITstar 5 s x 1: 19.28 m; visibility graph (175 nodes): 19.13 m)"``.
    time_s : float
        Wall time spent computing it, seconds.
    judge_ok : bool
        Whether :func:`apf.judge_path` accepts ``path``.
    judge_detail : str
        The judge's sentence when it rejects the path (empty when accepted).
    straight_m : float
        ``|goal - start|``, the lower bound of every path's length.
    min_clearance_m : float
        Exact least distance of ``path`` to the obstacles, metres.
    budget_s : float
        BIT*'s budget per run, seconds.
    runs : int
        BIT* runs (seeds ``seed .. seed + runs - 1``).
    seed : int
        The first seed of OMPL's random number generator.
    cached : bool
        True when read from the cache rather than computed in this call.
    """

    scene: str
    scene_hash: str
    length_m: float
    path: np.ndarray = field(repr=False, compare=False)
    method: str
    time_s: float
    judge_ok: bool
    judge_detail: str
    straight_m: float
    min_clearance_m: float
    budget_s: float
    runs: int
    seed: int
    cached: bool = False

    @property
    def ok(self) -> bool:
        """A usable reference: a path the judge accepts, at least as long as the straight line."""
        return self.judge_ok and math.isfinite(self.length_m) and self.length_m >= self.straight_m - 1e-9

    def ratio(self, length_m: float) -> float:
        """``length_m / length_m(reference)``; ``nan`` when this reference is not usable."""
        return float(length_m) / self.length_m if self.ok else float("nan")


def scene_hash(scene: Scene) -> str:
    """A short fingerprint of the scene's content (everything but its name and source, with the flight bounds apf
    derives from it): 16 hex digits."""
    data = scene.to_dict()
    data.pop("name", None)
    data["flight_bounds_min"] = scene.flight_bounds_min.tolist()   # the ground rule's floor, derived by apf
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------------- exact shortening
def _keeper(scene: Scene) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``keeps(a, b)``: whether each segment ``a_i b_i`` stays in the flight bounds (both ends in them) and keeps the
    clearance, as :meth:`apf.obstacles.ObstacleSet.segments_keep` decides (which measures a segment only against the
    obstacles whose bounding box, grown by the clearance, it meets)."""
    geo, c = scene.geometry, float(scene.clearance)
    low, high = scene.flight_bounds_min, scene.bounds_max

    def keeps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a, b = np.atleast_2d(np.asarray(a, dtype=float)), np.atleast_2d(np.asarray(b, dtype=float))
        inside = np.all((a >= low) & (a <= high) & (b >= low) & (b <= high), axis=1)
        ok = np.zeros(len(a), dtype=bool)
        k = np.flatnonzero(inside)
        if k.size:
            ok[k] = geo.segments_keep(a[k], b[k], c)
        return ok

    return keeps


def _shortcut(P: np.ndarray, keeps) -> np.ndarray:
    """Greedy shortcuts: from each kept vertex, jump to the farthest later vertex whose segment keeps."""
    out, i, n = [0], 0, len(P)
    while i < n - 1:
        js = np.arange(n - 1, i, -1)
        ok = keeps(np.repeat(P[i][None], len(js), axis=0), P[js])
        j = int(js[int(np.argmax(ok))]) if ok.any() else i + 1
        out.append(j)
        i = j
    return P[out]


def _surface_direction(scene: Scene, p: np.ndarray, g: np.ndarray, reach: float) -> np.ndarray | None:
    """``g`` less its component into the nearest obstacle at ``p`` (numerical gradient of the exact distance), or
    ``None`` when no obstacle is within ``reach`` or nothing is left."""
    geo = scene.geometry
    d = len(p)
    h = 1e-5
    pts = np.vstack([p, p + h * np.eye(d), p - h * np.eye(d)])
    dist = geo.distance(pts)
    if not np.all(np.isfinite(dist)) or dist[0] > reach:
        return None
    n = (dist[1:d + 1] - dist[d + 1:]) / (2 * h)
    norm = np.linalg.norm(n)
    if norm < 1e-9:
        return None
    n /= norm
    into = float(g @ n)
    if into >= 0:
        return None
    t = g - into * n
    size = np.linalg.norm(t)
    return t / size if size > 1e-12 else None


def _try(P: np.ndarray, i: int, D: np.ndarray, steps: np.ndarray, keeps) -> tuple[float, int, float]:
    """The shortest place ``P[i] + step * D[k]`` (over every direction ``k`` and step) where both segments of vertex
    ``i`` keep the clearance: its length (the two segments), ``k`` and step; ``inf`` when none keeps."""
    a, p, b = P[i - 1], P[i], P[i + 1]
    X = (p[None, None, :] + steps[None, :, None] * D[:, None, :]).reshape(-1, len(p))
    fam = np.repeat(np.arange(len(D)), len(steps))
    # a point on the segment p-a keeps a-x by itself (a piece of a kept segment): direction 1; likewise p-b: 2
    ia, ib = np.flatnonzero(fam != 1), np.flatnonzero(fam != 2)
    res = keeps(np.vstack([np.repeat(a[None], len(ia), 0), X[ib]]), np.vstack([X[ia], np.repeat(b[None], len(ib), 0)]))
    ok = np.ones(len(X), dtype=bool)
    ok[ia] &= res[:len(ia)]
    ok[ib] &= res[len(ia):]
    length = np.linalg.norm(X - a, axis=1) + np.linalg.norm(b - X, axis=1)
    length[~ok] = np.inf
    j = int(np.argmin(length))
    return float(length[j]), int(fam[j]), float(steps[j % len(steps)])


def _move(scene: Scene, P: np.ndarray, i: int, keeps, reach: float) -> float:
    """Move vertex ``i`` to the shortest of the tried places where both of its segments keep; the length gained."""
    a, p, b = P[i - 1], P[i], P[i + 1]
    la, lb = np.linalg.norm(p - a), np.linalg.norm(b - p)
    before = la + lb
    ab = b - a
    t = float(np.clip((p - a) @ ab / max(ab @ ab, 1e-300), 0.0, 1.0))
    dirs = [a + t * ab - p, a - p, b - p]          # to the chord; along the segment to a; along the one to b
    g = (a - p) / max(la, 1e-300) + (b - p) / max(lb, 1e-300)
    surface = _surface_direction(scene, p, g, reach) if np.linalg.norm(g) > 1e-9 else None
    if surface is not None:
        dirs.append(surface * max(np.linalg.norm(dirs[0]), 1e-3 * before))
    D = np.array(dirs)
    length, k, step = _try(P, i, D, _STEPS, keeps)
    if not length < before - 1e-12:
        return 0.0
    P[i] = p + step * D[k]
    return before - length


def _slide(P: np.ndarray, lo: int, hi: int, keeps) -> float:
    """Translate the run of vertices ``P[lo:hi]`` (not the path's ends) along a coordinate axis, the way and as far
    as the length falls and the segments from ``P[lo - 1]`` to ``P[hi]`` keep the clearance; the length gained.

    Only the two segments at the run's ends change length, so the gradient picks the way; the axes are where box
    edges run, so that a run wrapped round an edge can slide along it (the height of an arc round a pillar, where
    a path crosses a ledge), which moves of one vertex at a time do only slowly."""
    u1 = P[lo] - P[lo - 1]
    u2 = P[hi] - P[hi - 1]
    n1, n2 = np.linalg.norm(u1), np.linalg.norm(u2)
    if n1 < 1e-12 or n2 < 1e-12:
        return 0.0
    grad = u1 / n1 - u2 / n2                  # d(length)/d(shift)
    scale = 0.5 * float(np.linalg.norm(P[hi] - P[lo - 1]))
    steps = scale * 0.5 ** np.arange(12)
    axes = [k for k in range(P.shape[1]) if abs(grad[k]) > 1e-9]
    if not axes:
        return 0.0
    V = np.zeros((len(axes), P.shape[1]))
    V[np.arange(len(axes)), axes] = -np.sign(grad[axes])
    shifts = (V[:, None, :] * steps[None, :, None]).reshape(-1, P.shape[1])      # (K, d)
    run = P[lo:hi]
    before = n1 + n2
    after = (np.linalg.norm(run[0][None] + shifts - P[lo - 1], axis=1)
             + np.linalg.norm(P[hi] - run[-1][None] - shifts, axis=1))
    order = [k for k in np.argsort(after, kind="stable") if after[k] < before - 1e-12]
    if not order:
        return 0.0
    m = len(run) + 1
    Q = np.concatenate([np.repeat(P[lo - 1][None, None], len(order), 0), run[None] + shifts[order][:, None, :],
                        np.repeat(P[hi][None, None], len(order), 0)], axis=1)             # (K, m + 1, d)
    ok = keeps(Q[:, :-1].reshape(-1, P.shape[1]), Q[:, 1:].reshape(-1, P.shape[1])).reshape(len(order), m).all(1)
    if not ok.any():
        return 0.0
    k = int(np.argmax(ok))
    P[lo:hi] = Q[k, 1:-1]
    return before - float(after[order[k]])


def _cut_corners(P: np.ndarray, delta: float) -> np.ndarray:
    """Two new vertices beside each vertex where the path turns by more than ``_BEND_RAD``, ``delta`` (at most 0.3
    of the segment) along each of its segments: room for the path to wrap round a rounded edge with more vertices.
    Only splits segments, so the path and its length stay the same."""
    out = [P[0]]
    for i in range(1, len(P) - 1):
        u, w = P[i - 1] - P[i], P[i + 1] - P[i]
        lu, lw = np.linalg.norm(u), np.linalg.norm(w)
        if lu < 1e-12 or lw < 1e-12 or u @ w / (lu * lw) < -_COS_BEND:   # (almost) no bend: keep it alone
            out.append(P[i])
            continue
        out += [P[i] + min(delta, 0.3 * lu) * u / lu, P[i], P[i] + min(delta, 0.3 * lw) * w / lw]
    out.append(P[-1])
    return np.array(out)


def shorten(scene: Scene, path: np.ndarray, *, levels: int = 5, rounds: int = 200, time_s: float = 20.0,
            tol: float = 1e-7) -> np.ndarray:
    """Tighten a feasible polyline in exact geometry (see the module docstring, step 3); never lengthens it, and
    every segment of the result stays in the flight bounds and keeps the clearance.

    Parameters
    ----------
    scene : Scene
    path : array, shape (n, d)
        A path from the start to the goal whose segments keep the clearance.
    levels : int
        Refinement levels: after the first, each puts two vertices beside every bend (at the clearance from it,
        half as far at each further level) before its rounds of vertex moves.
    rounds : int
        At most this many rounds of moves (slides of runs of vertices, then moves of single vertices) per level.
    time_s : float
        Wall-time budget, seconds (checked between vertex moves).
    tol : float
        A level ends when a round gains less than ``tol`` times the length.
    """
    keeps = _keeper(scene)
    P = np.array(path, dtype=float)
    if len(P) < 3:
        return P
    deadline = time.perf_counter() + time_s
    reach = 3.0 * max(float(scene.clearance), 1e-3)
    cut = max(float(scene.clearance), 1e-3)
    P = _shortcut(P, keeps)
    for level in range(levels):
        if level:
            P = _cut_corners(P, cut * 0.5 ** (level - 1))
        active = np.ones(len(P), dtype=bool)
        tiny = 1e-3 * tol * path_length(P)
        for _ in range(rounds):
            gained, active = _round(scene, P, keeps, active, reach, tiny, deadline)
            if gained < tol * path_length(P) or time.perf_counter() > deadline:
                break
        P = _shortcut(P, keeps)
        if time.perf_counter() > deadline:
            break
    return P


def _round(scene: Scene, P: np.ndarray, keeps: Callable, active: np.ndarray, reach: float, tiny: float,
           deadline: float) -> tuple[float, np.ndarray]:
    """One round of :func:`shorten`'s moves on ``P`` (in place): runs of vertices slid along an axis, then each
    ``active`` vertex moved (at most ``reach`` metres). The length gained, and which vertices the next round moves
    (those beside a move that gained more than ``tiny`` metres). Each kind of move stops at ``deadline`` (a
    ``time.perf_counter()`` value)."""
    gained = 0.0
    nxt = np.zeros(len(P), dtype=bool)
    for width in _RUNS:            # runs of vertices slid together along an axis
        for lo in range(1, len(P) - width, max(width // 2, 1)):
            g = _slide(P, lo, lo + width, keeps)
            gained += g
            if g > tiny:
                nxt[max(lo - 1, 1):lo + width + 1] = True
            if time.perf_counter() > deadline:
                break
    for i in range(1, len(P) - 1):
        if not active[i]:
            continue
        g = _move(scene, P, i, keeps, reach)
        gained += g
        if g > tiny:     # the neighbours may move further now
            nxt[max(i - 1, 1):i + 2] = True
        if time.perf_counter() > deadline:
            break
    return gained, nxt


# ---------------------------------------------------------------------------------------------------- candidates
def _ends(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Where the flight band is entered and left: the take-off and landing points (the start and the goal, raised
    vertically into the band when they lie below it)."""
    return (np.asarray(getattr(scene, "takeoff_point", scene.start), dtype=float),
            np.asarray(getattr(scene, "landing_point", scene.goal), dtype=float))


def _with_legs(scene: Scene, P: np.ndarray) -> np.ndarray:
    """``P`` (take-off to landing point) with the vertical legs from the start and to the goal where they differ."""
    parts = [np.asarray(scene.start, dtype=float)[None]] if np.any(P[0] != scene.start) else []
    parts.append(P)
    if np.any(P[-1] != scene.goal):
        parts.append(np.asarray(scene.goal, dtype=float)[None])
    return np.vstack(parts)


def _nearest_on(p0: np.ndarray, p1: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The point of each segment ``p0_k p1_k`` nearest to the segment ``s t`` (closest points of two segments)."""
    d1, d2, r = p1 - p0, t - s, p0 - s
    a, e, f = np.einsum("ij,ij->i", d1, d1), float(d2 @ d2), r @ d2
    b, c = d1 @ d2, np.einsum("ij,ij->i", d1, r)
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(den > 1e-12 * np.maximum(a * e, 1e-300), np.clip((b * f - c * e) / den, 0.0, 1.0), 0.0)
        w = (b * u + f) / max(e, 1e-300)
        u = np.where(w < 0, np.clip(-c / np.maximum(a, 1e-300), 0.0, 1.0),
                     np.where(w > 1, np.clip((b - c) / np.maximum(a, 1e-300), 0.0, 1.0), u))
    return p0 + u[:, None] * d1


def _nodes(scene: Scene, spacing: float, max_nodes: int, limit: float | None, s: np.ndarray,
           t: np.ndarray) -> tuple[np.ndarray | None, bool]:
    """The visibility graph's nodes, and whether the graph is dense (every pair an edge).

    Points along the edges (3-D) or the corners (2-D) of every obstacle's bounding box grown by slightly more than
    the clearance, in the flight bounds, keeping the clearance, inside the ellipsoid ``|x - s| + |x - t| <= limit``
    (no path longer than ``limit`` is sought; a box farther from the segment ``s t`` than the ellipsoid's half
    width is left out). When the corners of the boxes left are more than ``max_nodes``, the graph is sparse: the
    corners and, in 3-D, each edge's point nearest the segment ``s t``, each joined to its nearest nodes only
    (``None`` when even those are more than ten times ``max_nodes``)."""
    d = scene.dimension
    lo, hi = _grown_boxes(scene, limit, s, t)
    corner_bits = np.array([[(k >> j) & 1 for j in range(d)] for k in range(2 ** d)], dtype=float)
    dense = len(lo) * 2 ** d <= max_nodes
    if not dense and len(lo) * (2 ** d + (12 if d == 3 else 0)) > 10 * max_nodes:
        return None, False
    pts = [(lo[:, None, :] + corner_bits[None] * (hi - lo)[:, None, :]).reshape(-1, d)]
    if d == 3 and dense:
        pts += _edge_points(lo, hi, spacing, max_nodes)
    elif d == 3:
        pts += _nearest_edge_points(lo, hi, s, t)
    X = np.unique(np.round(np.vstack(pts), 12), axis=0) if len(lo) else np.zeros((0, d))
    return _free_nodes(scene, X, limit, s, t), dense


def _grown_boxes(scene: Scene, limit: float | None, s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The corners ``lo``, ``hi`` (each ``(boxes, d)``) of the obstacles' bounding boxes grown by slightly more than
    the clearance, less those farther from the segment ``s t`` than the half width of the ellipsoid
    ``|x - s| + |x - t| <= limit`` (none left out when ``limit`` is None)."""
    from apf.geometry import segment_box_distance

    d, c = scene.dimension, float(scene.clearance)
    grow = c * (1 + 1e-4) + 1e-6
    lo = np.array([o.bounding_box[0] for o in scene.obstacles], dtype=float).reshape(-1, d) - grow
    hi = np.array([o.bounding_box[1] for o in scene.obstacles], dtype=float).reshape(-1, d) + grow
    if limit is not None and len(lo):
        half_width = math.sqrt(max(limit ** 2 - float(np.sum((t - s) ** 2)), 0.0)) / 2
        near = segment_box_distance(s[None], t[None], lo, hi)[0] <= half_width + 1e-9
        lo, hi = lo[near], hi[near]
    return lo, hi


def _edge_points(lo: np.ndarray, hi: np.ndarray, spacing: float, max_nodes: int) -> list[np.ndarray]:
    """The nodes of a dense 3-D graph along the 12 edges of every box ``lo``, ``hi``: evenly spaced, at most
    ``spacing`` metres apart, or wider where the edges would hold more nodes than ``max_nodes`` less the corners
    (2 to 65 an edge, its ends included)."""
    total = 4 * float(np.sum(hi - lo))
    step = max(spacing, total / max(max_nodes - 8 * len(lo), 1))
    pts = []
    for j in range(len(lo)):
        for axis in range(3):
            others = [k for k in range(3) if k != axis]
            n = int(np.clip(np.ceil((hi[j, axis] - lo[j, axis]) / step), 1, 64)) + 1
            u = np.linspace(lo[j, axis], hi[j, axis], n)
            for bits in ((0, 0), (0, 1), (1, 0), (1, 1)):
                e = np.empty((n, 3))
                e[:, axis] = u
                for k, bit in zip(others, bits, strict=True):
                    e[:, k] = hi[j, k] if bit else lo[j, k]
                pts.append(e)
    return pts


def _nearest_edge_points(lo: np.ndarray, hi: np.ndarray, s: np.ndarray, t: np.ndarray) -> list[np.ndarray]:
    """The nodes of a sparse 3-D graph besides the corners: the point of each of the 12 edges of every box ``lo``,
    ``hi`` nearest the segment ``s t`` (12 arrays, one per edge, of one point a box)."""
    pts = []
    for axis in range(3):
        for bits in ((0, 0), (0, 1), (1, 0), (1, 1)):
            p0, p1 = lo.copy(), lo.copy()
            p1[:, axis] = hi[:, axis]
            for k, bit in zip([k for k in range(3) if k != axis], bits, strict=True):
                if bit:
                    p0[:, k] = p1[:, k] = hi[:, k]
            pts.append(_nearest_on(p0, p1, s, t))
    return pts


def _free_nodes(scene: Scene, X: np.ndarray, limit: float | None, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The candidate nodes ``X`` that are in the flight bounds, inside the ellipsoid ``|x - s| + |x - t| <= limit``
    (when ``limit`` is not None) and keep the clearance."""
    low, high = scene.flight_bounds_min, scene.bounds_max
    X = X[np.all((X >= low) & (X <= high), axis=1)]
    if limit is not None:
        X = X[np.linalg.norm(X - s, axis=1) + np.linalg.norm(X - t, axis=1) <= limit]
    if len(X) and scene.geometry:
        X = X[scene.geometry.distance(X) >= float(scene.clearance)]
    return X


@dataclass(frozen=True)
class _GraphSpec:
    """How :func:`_graph_path` builds its visibility graph (the arguments of :func:`_nodes`).

    Attributes
    ----------
    spacing : float
        Metres between neighbouring nodes along a box edge in a dense 3-D graph (at most; wider where the edges
        would hold more nodes than ``max_nodes`` less the corners).
    max_nodes : int
        The most corners of a dense graph (every pair of nodes an edge); more make the graph sparse.
    limit : float or None
        The longest path sought, metres: the nodes lie in the ellipsoid of such paths (``None``: anywhere).
    neighbours : int
        How many nearest nodes each node of a sparse graph is joined to.
    """

    spacing: float
    max_nodes: int
    limit: float | None
    neighbours: int = 96


def _graph_path(scene: Scene, s: np.ndarray, t: np.ndarray, graph: _GraphSpec, *,
                time_s: float) -> tuple[np.ndarray | None, int]:
    """A* from ``s`` to ``t`` over the visibility graph of :func:`_nodes` (built as ``graph`` says): every pair of
    nodes is an edge when its segment keeps the clearance (a sparse graph: every node and its ``graph.neighbours``
    nearest), checked exactly and in batches as nodes are expanded, for at most ``time_s`` seconds. The path and the
    node count (``None`` and the count when there is no path or no time left; ``None`` and -1 when the nodes would
    be too many)."""
    X, dense = _nodes(scene, graph.spacing, graph.max_nodes, graph.limit, s, t)
    if X is None:
        return None, -1
    X = np.vstack([s, t, X])
    m = len(X)
    nbrs = None
    if not dense:
        from scipy.spatial import cKDTree

        k = min(graph.neighbours + 1, m)
        _, nbrs = cKDTree(X).query(X, k=k)
        nbrs = np.asarray(nbrs).reshape(m, k)[:, 1:]
    keeps = _keeper(scene)
    h = np.linalg.norm(X - t, axis=1)
    g = np.full(m, np.inf)
    g[0] = 0.0
    parent = np.full(m, -1)
    closed = np.zeros(m, dtype=bool)
    deadline = time.perf_counter() + time_s
    while time.perf_counter() < deadline:
        f = np.where(closed, np.inf, g + h)
        v = int(np.argmin(f))
        if not np.isfinite(f[v]):
            return None, m
        if v == 1:
            order = [1]
            while order[-1] != 0:
                order.append(int(parent[order[-1]]))
            return X[order[::-1]], m
        closed[v] = True
        pool = np.arange(m) if nbrs is None else np.unique(np.append(nbrs[v], 1))   # the goal: tried from everywhere
        via = g[v] + np.linalg.norm(X[pool] - X[v], axis=1)
        sel = ~closed[pool] & (via < g[pool] - 1e-12)
        cand, via = pool[sel], via[sel]
        if cand.size:
            ok = keeps(np.repeat(X[v][None], cand.size, axis=0), X[cand])
            better = cand[ok]
            g[better], parent[better] = via[ok], v
    return None, m


def _planner_class():
    from ompl import geometric as og

    for name in ("BITstar", "ABITstar", "RRTstar"):
        if hasattr(og, name):
            return name, getattr(og, name)
    raise ImportError("OMPL has none of BITstar, ABITstar, RRTstar")


def _ompl_path(scene: Scene, s: np.ndarray, t: np.ndarray, time_s: float, seed: int,
               planner: str | None = None) -> np.ndarray | None:
    """One run of OMPL's optimal planner (or ``planner``, e.g. ``"RRTConnect"``) from ``s`` to ``t`` with exact
    motion checks, optimising path length; the simplified path, or ``None``."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)   # re-seeding a process that sampled before is logged as an error, yet it works
    ou.RNG.setSeed(int(seed))
    ou.setLogLevel(ou.LOG_WARN)
    d, c = scene.dimension, float(scene.clearance)
    keeps_point = scene.geometry.point_test(c)
    keeps = _keeper(scene)
    low, high = scene.flight_bounds_min, scene.bounds_max
    space = ob.RealVectorStateSpace(d)
    bounds = ob.RealVectorBounds(d)
    for k in range(d):
        bounds.setLow(k, float(low[k]))
        bounds.setHigh(k, float(high[k]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()

    def vec(state) -> np.ndarray:
        return np.array([state[k] for k in range(d)])

    ss.setStateValidityChecker(lambda state: bool(keeps_point(vec(state))))

    class ExactMotion(ob.MotionValidator):
        """A motion is valid when its segment keeps the clearance (exact)."""

        def checkMotion(self, s1, s2, *last):   # OMPL's name
            ok = bool(keeps(vec(s1), vec(s2))[0])
            if not ok and last:      # the overload that reports the last valid state: say "none beyond s1"
                try:
                    last[0].second = 0.0
                except (AttributeError, TypeError):
                    pass
            return ok

    si.setMotionValidator(ExactMotion(si))
    a, b = space.allocState(), space.allocState()
    for k in range(d):
        a[k], b[k] = float(s[k]), float(t[k])
    ss.setStartAndGoalStates(a, b)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    cls = getattr(og, planner) if planner else _planner_class()[1]
    ss.setPlanner(cls(si))
    ss.setup()
    solved = ss.solve(float(time_s))
    if not (bool(solved) and ss.haveExactSolutionPath()):
        return None
    path = ss.getSolutionPath()
    og.PathSimplifier(si).simplifyMax(path)
    P = np.array([vec(state) for state in path.getStates()])
    P[0], P[-1] = s, t
    return P


def shortest_reference(scene: Scene, *, time_s: float = 5.0, seed: int = 1, runs: int = 1,
                       shorten_s: float = 30.0, graph_s: float = 60.0, max_nodes: int = 2500) -> Reference:
    """The shortest path found between the scene's start and goal that keeps the clearance (module docstring).

    Parameters
    ----------
    scene : Scene
    time_s : float
        BIT*'s budget per run, seconds.
    seed : int
        OMPL's seed of the first run (the others: ``seed + 1``, ...).
    runs : int
        BIT* runs with different seeds.
    shorten_s : float
        Wall-time budget of each call of :func:`shorten`, seconds (one level on every candidate, then all levels
        on the shortest).
    graph_s : float
        Wall-time budget of the visibility graph's search, seconds.
    max_nodes : int
        Most nodes of the dense visibility graph (the spacing along edges grows to fit); beyond, the sparse graph
        (none when even that would have more than ten times as many nodes).

    Returns
    -------
    Reference
        The shortest of the shortened candidates, judged by :func:`apf.judge_path`: ``judge_ok`` False (with the
        judge's sentence) when it rejects the path, ``length_m`` ``nan`` and an empty path when no candidate was
        found.
    """
    t0 = time.perf_counter()
    d = scene.dimension
    straight = float(np.linalg.norm(scene.goal - scene.start))
    s, t = _ends(scene)
    line = np.array([s, t])
    best: np.ndarray | None = None
    runs = max(1, int(runs))
    if bool(_keeper(scene)(line[:1], line[1:])[0]) and bool(judge_path(scene, _with_legs(scene, line)).ok):
        best, method = line, "straight line"
    else:
        name, _ = _planner_class()
        found: list[str] = []
        for r in range(runs):
            P = _ompl_path(scene, s, t, time_s, seed + r)
            if P is None:
                continue
            P = shorten(scene, P, levels=1, time_s=shorten_s)
            found.append(f"{path_length(P):.4f}")
            if best is None or path_length(P) < path_length(best):
                best, method = P, f"ompl-{name}"
        tried = [f"ompl-{name} {time_s:g} s x {runs}: " + (", ".join(found) + " m" if found else "no path")]
        if best is None:   # a first path for the graph's ellipsoid, from the planner that finds one fastest
            P = _ompl_path(scene, s, t, time_s, seed, planner="RRTConnect")
            if P is not None:
                best, method = shorten(scene, P, levels=1, time_s=shorten_s), "ompl-RRTConnect"
                tried.append(f"ompl-RRTConnect {time_s:g} s: {path_length(best):.4f} m")
            else:
                tried.append(f"ompl-RRTConnect {time_s:g} s: no path")
        extent = float(np.max(scene.bounds_max - scene.flight_bounds_min))
        limit = 1.05 * path_length(best) if best is not None else None   # room for the graph's sharp corners
        graph = _GraphSpec(spacing=max(float(scene.clearance), extent / 40), max_nodes=max_nodes, limit=limit)
        G, m = _graph_path(scene, s, t, graph, time_s=graph_s)
        if G is not None:
            G = shorten(scene, G, levels=1, time_s=shorten_s)
            tried.append(f"visibility graph ({m} nodes): {path_length(G):.4f} m")
            if best is None or path_length(G) < path_length(best):
                best, method = G, "visibility graph"
        else:
            tried.append("visibility graph: " + ("too many obstacles" if m < 0 else f"no path ({m} nodes)"))
        if best is not None:   # the candidates were only straightened (one level): wrap the best round its edges
            best = shorten(scene, best, time_s=shorten_s)
        method = (f"{method} + shorten (" if best is not None else "no path (") + "; ".join(tried) + ")"
    h = scene_hash(scene)
    elapsed = time.perf_counter() - t0
    if best is None:
        return Reference(scene.name, h, float("nan"), np.zeros((0, d)), method, elapsed, False, "no path",
                         straight, float("nan"), float(time_s), runs, int(seed))
    best = _with_legs(scene, best)
    verdict = judge_path(scene, best)
    return Reference(scene.name, h, path_length(best), best, method, elapsed, bool(verdict.ok), verdict.detail,
                     straight, float(verdict.min_clearance_m), float(time_s), runs, int(seed))


# ---------------------------------------------------------------------------------------------------- the cache
def _row(ref: Reference) -> dict:
    return {"scene": ref.scene, "scene_hash": ref.scene_hash, "length_m": repr(float(ref.length_m)),
            "straight_m": repr(float(ref.straight_m)), "judge_ok": str(bool(ref.judge_ok)),
            "judge_detail": ref.judge_detail, "min_clearance_m": repr(float(ref.min_clearance_m)),
            "method": ref.method, "time_s": f"{ref.time_s:.3f}", "budget_s": repr(float(ref.budget_s)),
            "runs": str(ref.runs), "seed": str(ref.seed), "points": str(len(ref.path)),
            "path": json.dumps(np.asarray(ref.path, dtype=float).tolist(), separators=(",", ":"))}


def _from_row(row: dict) -> Reference:
    path = np.array(json.loads(row["path"] or "[]"), dtype=float)
    return Reference(row["scene"], row["scene_hash"], float(row["length_m"]), path, row["method"],
                     float(row["time_s"]), row["judge_ok"] == "True", row["judge_detail"], float(row["straight_m"]),
                     float(row["min_clearance_m"]), float(row["budget_s"]), int(row["runs"]), int(row["seed"]),
                     cached=True)


def load_cache(path: str | Path = CACHE) -> dict[tuple[str, str], Reference]:
    """The cached references by ``(scene name, scene hash)`` (empty when the file does not exist)."""
    path = Path(path)
    if not path.exists():
        return {}
    csv.field_size_limit(1 << 26)
    with open(path, newline="") as fh:
        return {(r["scene"], r["scene_hash"]): _from_row(r) for r in csv.DictReader(fh)}


def store(refs: Iterable[Reference], path: str | Path = CACHE) -> None:
    """Add or replace references in the cache (rows sorted by scene name; other rows kept)."""
    path = Path(path)
    rows = load_cache(path)
    for ref in refs:
        rows[(ref.scene, ref.scene_hash)] = ref
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=_FIELDS)
        w.writeheader()
        for key in sorted(rows):
            w.writerow(_row(rows[key]))
    tmp.replace(path)


def cached(scene: Scene, refs: dict[tuple[str, str], Reference]) -> Reference | None:
    """The reference of ``scene`` in ``refs`` (:func:`load_cache`), its path judged again in this scene (the judge's
    rule may have changed since it was stored); ``None`` when there is none for this name and content."""
    hit = refs.get((scene.name, scene_hash(scene)))
    if hit is None or len(hit.path) < 2:
        return hit
    verdict = judge_path(scene, hit.path)
    return dataclasses.replace(hit, judge_ok=bool(verdict.ok), judge_detail=verdict.detail,
                               min_clearance_m=float(verdict.min_clearance_m))


def reference_for(scene: Scene, *, time_s: float = 5.0, seed: int = 1, runs: int = 1, refresh: bool = False,
                  cache: str | Path | None = CACHE) -> Reference:
    """The cached reference of ``scene`` (same name and content), computed and stored when missing or ``refresh``.

    A cached path is judged again (the judge's rule may have changed since it was stored). ``cache=None`` computes
    without reading or writing any file.
    """
    if cache is not None and not refresh:
        hit = cached(scene, load_cache(cache))
        if hit is not None:
            return hit
    ref = shortest_reference(scene, time_s=time_s, seed=seed, runs=runs)
    if cache is not None:
        store([ref], cache)
    return ref


# ---------------------------------------------------------------------------------------------------- command line
def suite_scenes(names: Iterable[str]) -> list[Scene]:
    """The scenes of the suites ``comparisons/suites/<name>.yaml`` (or suite files), validated, in order."""
    from apf import scene_from_dict
    from comparisons.suite import load_suite

    here = Path(__file__).resolve().parent / "suites"
    out = []
    for name in names:
        path = Path(name) if name.endswith((".yaml", ".yml")) else here / f"{name}.yaml"
        out += [scene_from_dict(data, source=str(path)) for _, data, _ in load_suite(path).scenes]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Compute and cache the shortest reference paths of suite scenes.")
    ap.add_argument("--suite", nargs="+", default=["standard", "paths"], help="suite names or files")
    ap.add_argument("--scene", nargs="*", default=None, help="only these scene names")
    ap.add_argument("--time-s", type=float, default=5.0, help="BIT*'s budget per run, seconds (default 5)")
    ap.add_argument("--runs", type=int, default=1, help="BIT* runs with different seeds (default 1)")
    ap.add_argument("--refresh", action="store_true", help="recompute references already in the cache")
    ap.add_argument("--cache", default=str(CACHE), help="the cache file (default: results/reference_lengths.csv)")
    args = ap.parse_args(argv)
    for scene in suite_scenes(args.suite):
        if args.scene and scene.name not in args.scene:
            continue
        ref = reference_for(scene, time_s=args.time_s, runs=args.runs, refresh=args.refresh, cache=args.cache)
        flag = "" if ref.ok else "  NOT USABLE: " + (ref.judge_detail or ref.method)
        print(f"{scene.name}: {ref.length_m:.4f} m (straight {ref.straight_m:.4f} m), {ref.method}, "
              f"{ref.time_s:.1f} s{' (cached)' if ref.cached else ''}{flag}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
