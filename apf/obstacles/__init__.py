"""Obstacle types behind one protocol (``apf/obstacles/base.py``), and a scene's obstacles as one set.

The registry, ``TYPES``, maps a scene file's ``type`` to the module and class that implement it; a module is
imported only when a scene uses its type (terrain needs rasterio, meshes trimesh).

Adding a type
-------------
1. Write ``apf/obstacles/<type>.py``: a frozen dataclass subclassing :class:`~apf.obstacles.base.Obstacle` that
   gives everything the protocol asks for (scene-file entry, field terms in CasADi, the safe-zone inflation and its
   bound with the proof in the module docstring, exact point and segment distances, bounding box, pictures,
   RotorPy blocks, summary).
2. Add one line to ``TYPES`` below (:class:`apf.plugins.Registry`: the idiom of every family of plug-ins).
3. Add its property tests in ``tests/apf/`` (exact distance against dense sampling, ``U <= u_safe`` implies the
   clearance, segment distance never above the sampled minimum).

Nothing outside ``apf/obstacles/`` names a type: the scene, the field, the safe zone, the judge, the planners, the
smoother, minimum snap, the setpoints, the flight check and the plots reach obstacles through :class:`ObstacleSet`
and the protocol.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal, overload

import numpy as np

from apf._types import BoolArray
from apf.errors import SceneError
from apf.obstacles.base import Obstacle, ParseContext, key_name
from apf.plugins import Registry

COARSE_POINTS = 256
"""Points of a long polyline whose exact distances are taken first, to bound the others
(:meth:`ObstacleSet.path_clearance`)."""

_DENSE_OBSTACLES = 64
"""Up to this many obstacles a segment test tries every one's bounding box; beyond, a k-d tree picks the near ones."""

_SEGMENT_CHUNK = 64
"""Segments measured at a time by :meth:`ObstacleSet.path_clearance`'s branch and bound."""

__all__ = ["TYPES", "Obstacle", "ObstacleSet", "ParseContext", "obstacle_from_dict", "obstacle_type"]

TYPES: Registry[type[Obstacle]] = Registry("obstacle type", {
    "box": "apf.obstacles.box:Box",
    "cylinder": "apf.obstacles.cylinder:Cylinder",
    "terrain": "apf.obstacles.terrain:Terrain",
    "mesh": "apf.obstacles.mesh:Mesh",
})
"""Scene-file ``type`` (any case) -> its class, ``"module:Class"`` imported on first use (a type of one's own, from
outside the package: ``TYPES.register("name", "module:Class")``)."""


def obstacle_type(kind: str) -> type[Obstacle]:
    """The class registered for ``kind`` (imported on first use)."""
    return TYPES[kind]


def obstacle_from_dict(raw: Any, ctx: ParseContext) -> Obstacle:
    """Read one ``obstacles[i]`` entry of a scene file (``type`` defaults to ``box``).

    Raises
    ------
    SceneError
        On an entry that is not a mapping, an unknown type or key, or what the type itself refuses.
    """
    if not isinstance(raw, Mapping):
        raise SceneError(ctx.source, ctx.key, raw, "expected a mapping {type: box, min: [...], max: [...]}")
    kind = raw.get("type", "box")
    if not isinstance(kind, str) or kind not in TYPES:
        raise SceneError(ctx.source, f"{ctx.key}.type", kind, f"unknown obstacle type (one of {', '.join(TYPES)})")
    cls = TYPES[kind]
    unknown = sorted(set(raw) - cls.keys, key=str)
    if unknown:
        raise SceneError(ctx.source, f"{ctx.key}.{key_name(unknown[0])}", raw[unknown[0]],
                         f"unknown key for a {cls.kind} (allowed: {', '.join(sorted(cls.keys))})")
    return cls.from_dict(raw, ctx)


class ObstacleSet:
    """A scene's obstacles as one set: exact distances, certified segment tests, corridors, bounding boxes.

    Obstacles are grouped by type; every query runs once per group through the type's own (vectorised) methods and
    takes the least value. Built once per scene (:attr:`apf.Scene.geometry`).

    Parameters
    ----------
    obstacles : sequence of Obstacle
    dimension : int
    """

    def __init__(self, obstacles: Sequence[Obstacle], dimension: int):
        self.obstacles = tuple(obstacles)
        self.dimension = int(dimension)
        groups: dict[type[Obstacle], list[int]] = {}
        for i, o in enumerate(self.obstacles):
            groups.setdefault(type(o), []).append(i)
        self.groups = tuple((cls, tuple(self.obstacles[i] for i in idx), np.array(idx)) for cls, idx in groups.items())
        d = self.dimension
        boxes = [o.bounding_box for o in self.obstacles]
        self.lo = np.array([b[0] for b in boxes], dtype=float).reshape(len(boxes), d)
        self.hi = np.array([b[1] for b in boxes], dtype=float).reshape(len(boxes), d)
        for a in (self.lo, self.hi):
            a.setflags(write=False)

    def __len__(self) -> int:
        return len(self.obstacles)

    def __bool__(self) -> bool:
        return bool(self.obstacles)

    def spans(self, z_low: float, z_high: float) -> bool:
        """Whether every obstacle is a vertical prism (:attr:`Obstacle.prism`) whose heights cover
        ``[z_low, z_high]`` (3-D; at least one obstacle): between those heights the scene is planar, a point's
        distance to every obstacle depends on its x and y only."""
        return (self.dimension == 3 and bool(self.obstacles) and all(cls.prism for cls, _, _ in self.groups)
                and bool(np.all(self.lo[:, 2] <= z_low)) and bool(np.all(self.hi[:, 2] >= z_high)))

    @functools.cached_property
    def ground(self) -> ObstacleSet:
        """The obstacles that are the ground (terrain), as a set of their own (built once)."""
        return ObstacleSet([o for o in self.obstacles if type(o).ground], self.dimension)

    # -- exact distances ------------------------------------------------------------------------------------------
    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance from each point ``(n, d)`` to the nearest obstacle, ``(n,)`` (``inf`` without any)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        out = np.full(len(P), np.inf)
        for cls, items, _ in self.groups:
            out = np.minimum(out, cls.distance(items, P))
        return out

    def nearest(self, point: np.ndarray) -> tuple[float, int]:
        """Signed distance from one point to the nearest obstacle and that obstacle's index (for messages)."""
        p = np.asarray(point, dtype=float).reshape(1, -1)
        best, where = np.inf, -1
        for cls, items, idx in self.groups:
            if cls.distance(items, p)[0] >= best:
                continue
            for o, i in zip(items, idx, strict=True):
                dist = float(cls.distance((o,), p)[0])
                if dist < best:
                    best, where = dist, int(i)
        return best, where

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Least signed distance along each segment ``a_i b_i`` to the nearest obstacle, ``(S,)`` (exact where
        >= 0, <= 0 where the segment reaches an obstacle)."""
        a, b = np.atleast_2d(np.asarray(a, dtype=float)), np.atleast_2d(np.asarray(b, dtype=float))
        out = np.full(len(a), np.inf)
        if len(a) == 0:
            return out
        for cls, items, _ in self.groups:
            out = np.minimum(out, cls.segment_distance(items, a, b))
        return out

    def polyline_clearance(self, path: np.ndarray) -> np.ndarray:
        """Least signed distance of each segment of a polyline to the obstacles, ``(n - 1,)`` (a single point: its
        distance, ``(1,)``)."""
        path = np.atleast_2d(np.asarray(path, dtype=float))
        if len(path) == 1:
            return self.distance(path)
        return self.segment_distance(path[:-1], path[1:])

    @overload
    def path_clearance(self, path: np.ndarray, *, return_index: Literal[False] = False) -> float: ...
    @overload
    def path_clearance(self, path: np.ndarray, *, return_index: Literal[True]) -> tuple[float, int]: ...
    @overload
    def path_clearance(self, path: np.ndarray, *, return_index: bool = False) -> float | tuple[float, int]: ...
    def path_clearance(self, path: np.ndarray, *, return_index: bool = False) -> float | tuple[float, int]:
        """Least distance from a polyline (segments included) to any obstacle, metres (negative: inside).

        Exact distances are taken only where the least value may be, by the 1-Lipschitz signed distance: first at
        every ``k``-th point (``k`` such that about :data:`COARSE_POINTS` are taken), which bounds each other point
        from below by ``d_j - |p_i - p_j|`` (``j`` the coarse point nearest along the path); only points whose bound
        is below the least coarse value get their exact distance. Then the segment test runs only on the segments
        whose lower bound ``(d_a + d_b - L) / 2`` (with the exact or bounded ``d``) is below the least point value,
        least bound first, until the bounds left exceed the least value found (branch and bound); a segment's exact
        distance is taken only to the obstacles whose bounding box, grown by the least value so far, it crosses
        (:meth:`_segment_distance_below`). The same number
        as ``min(polyline_clearance(path))``; ``return_index`` also gives a segment ``i`` (``path[i]`` to
        ``path[i + 1]``) where it is.
        """
        path = np.atleast_2d(np.asarray(path, dtype=float))
        if not self.obstacles or len(path) < 3:
            seg = self.polyline_clearance(path) if self.obstacles else np.full(max(len(path) - 1, 1), np.inf)
            i = int(np.argmin(seg))
            return (float(seg[i]), i) if return_index else float(seg[i])
        d, least = self._point_bounds(path)
        lb = 0.5 * (d[:-1] + d[1:] - np.linalg.norm(np.diff(path, axis=0), axis=1))
        cand = np.flatnonzero(lb <= least + 1e-9)
        cand = cand[np.argsort(lb[cand], kind="stable")]
        best, where, start = np.inf, int(cand[0]), 0
        while start < len(cand) and lb[cand[start]] <= best + 1e-9:   # branch and bound, least bound first
            chunk = cand[start:start + _SEGMENT_CHUNK]
            chunk = chunk[lb[chunk] <= best + 1e-9]
            seg = self._segment_distance_below(path[chunk], path[chunk + 1], min(best, least))
            j = int(np.argmin(seg))
            if seg[j] < best:
                best, where = float(seg[j]), int(chunk[j])
            start += _SEGMENT_CHUNK
        return (best, where) if return_index else best

    def _segment_distance_below(self, a: np.ndarray, b: np.ndarray, cap: float) -> np.ndarray:
        """:meth:`segment_distance` where it is at most ``cap``, and more than ``cap`` where it is more, ``(S,)``.

        An obstacle whose bounding box grown by ``cap`` the segment misses is farther than ``cap`` from it, so only the
        pairs the slab test finds (:meth:`_hit_pairs`) get their exact distance; a segment meeting an obstacle gets
        its signed value from :meth:`segment_distance`. A ``cap`` of zero or less (a point inside an obstacle)
        takes :meth:`segment_distance` at once."""
        if not np.isfinite(cap) or cap <= 0:
            return self.segment_distance(a, b)
        out = np.full(len(a), cap + 1e-9)
        seg, obs = self._hit_pairs(a, b, cap + 1e-9)
        if seg.size:
            np.minimum.at(out, seg, self._paired_distance(obs, a[seg], b[seg]))
        meet = np.flatnonzero(out <= 0)
        if meet.size:
            out[meet] = self.segment_distance(a[meet], b[meet])
        return out

    def _point_bounds(self, path: np.ndarray) -> tuple[np.ndarray, float]:
        """Lower bounds of the points' signed distances, exact at every point that may hold the least value (and at
        the coarse points), and the least exact value: see :meth:`path_clearance`."""
        n = len(path)
        k = max(1, n // COARSE_POINTS)
        if k == 1:
            d = self.distance(path)
            return d, float(d.min())
        coarse = np.unique(np.append(np.arange(0, n, k), n - 1))
        d = np.full(n, -np.inf)
        d[coarse] = self.distance(path[coarse])
        nearest = coarse[np.clip(np.searchsorted(coarse, np.arange(n) - k // 2), 0, len(coarse) - 1)]
        bound = d[nearest] - np.linalg.norm(path - path[nearest], axis=1)
        bound[coarse] = d[coarse]
        is_coarse = np.zeros(n, dtype=bool)
        is_coarse[coarse] = True
        todo = np.flatnonzero((bound <= d[coarse].min()) & ~is_coarse)
        d = bound
        if todo.size:
            d[todo] = self.distance(path[todo])
        return d, float(min(d[coarse].min(), d[todo].min(initial=np.inf)))

    def segments_keep(self, a: np.ndarray, b: np.ndarray, clearance: float, da: np.ndarray | None = None,
                      db: np.ndarray | None = None) -> np.ndarray:
        """Whether each segment ``a_i b_i`` keeps ``clearance`` from every obstacle (exact, no tolerance), ``(S,)``.

        Sufficient certificates spare the exact segment test: the point distances ``d_a, d_b`` of the ends and the
        length ``L`` with ``(d_a + d_b - L) / 2 >= clearance`` (1-Lipschitz). An end closer than ``clearance``
        breaks it. For the rest, an obstacle whose bounding box grown by ``clearance`` (plus 1 nm) the segment misses
        is farther than ``clearance`` from it (the obstacle lies in its box), so the exact segment distance is taken
        only to the obstacles whose grown box the segment crosses (:meth:`_hit_pairs`). ``da``, ``db``: the ends'
        distances when already known.
        """
        a, b = np.atleast_2d(np.asarray(a, dtype=float)), np.atleast_2d(np.asarray(b, dtype=float))
        if not self.obstacles:
            return np.ones(len(a), dtype=bool)
        da = self.distance(a) if da is None else da
        db = self.distance(b) if db is None else db
        ok: BoolArray = 0.5 * (da + db - np.linalg.norm(b - a, axis=1)) >= clearance
        rest = np.flatnonzero(~ok & (np.minimum(da, db) >= clearance))
        if rest.size:
            seg, obs = self._hit_pairs(a[rest], b[rest], clearance + 1e-9)
            ok[rest] = True
            if seg.size:
                gap = self._paired_distance(obs, a[rest[seg]], b[rest[seg]])
                near = (gap < clearance) | (gap <= 0)       # <= 0: the segment meets the obstacle
                ok[rest[seg[near]]] = False
        return ok

    @functools.cached_property
    def _box_index(self) -> tuple[np.ndarray, np.ndarray, Any, float]:
        """The obstacles much larger than the rest (a terrain's box: tried with every segment), the others, a k-d tree
        of the others' box centres in the horizontal plane (``None`` for a few obstacles: all are tried) and the
        largest horizontal half-diagonal of their boxes. Horizontal, as obstacles are mostly taller than wide
        (pillars, buildings): a 40 m pillar's box reaches 20 m from its centre in 3-D, half a metre across."""
        half = 0.5 * np.linalg.norm(self.hi - self.lo, axis=1)
        big = half > 4.0 * np.median(half)
        small = np.flatnonzero(~big)
        tree, half_xy = None, 0.0
        if small.size > _DENSE_OBSTACLES:
            from scipy.spatial import cKDTree

            lo, hi = self.lo[small, :2], self.hi[small, :2]
            tree, half_xy = cKDTree(0.5 * (lo + hi)), float(0.5 * np.linalg.norm(hi - lo, axis=1).max())
        return np.flatnonzero(big), small, tree, half_xy

    def _hit_pairs(self, a: np.ndarray, b: np.ndarray, grow: float) -> tuple[np.ndarray, np.ndarray]:
        """The pairs ``(i, j)`` where segment ``a_i b_i`` meets obstacle ``j``'s bounding box grown by ``grow``
        (slab test), as two index arrays. Candidates: for a few obstacles, those whose box overlaps the segment's
        (:meth:`_box_overlaps`); otherwise those whose box centre is horizontally within half the segment's
        horizontal length plus the largest grown horizontal half-diagonal of the segment's midpoint (k-d tree), and
        every segment with the boxes much larger than the rest. The slab test runs on the candidates in blocks of
        bounded memory."""
        from apf.geometry import BLOCK_ELEMENTS

        S, d = a.shape
        big, small, tree, half = self._box_index
        if tree is None:
            i, j = self._box_overlaps(a, b, grow)
        else:
            reach = 0.5 * np.linalg.norm(b[:, :2] - a[:, :2], axis=1) + half + grow * np.sqrt(2.0)
            found = tree.query_ball_point(0.5 * (a[:, :2] + b[:, :2]), reach, return_sorted=False)
            counts = np.fromiter(map(len, found), dtype=int, count=S)
            flat = np.fromiter(itertools.chain.from_iterable(found), dtype=int, count=int(counts.sum()))
            i = np.concatenate([np.repeat(np.arange(S), counts), np.repeat(np.arange(S), big.size)])
            j = np.concatenate([small[flat], np.tile(big, S)])
        hit = np.empty(i.size, dtype=bool)
        rows = max(1, BLOCK_ELEMENTS // (8 * d))
        for r in range(0, i.size, rows):
            k = slice(r, r + rows)
            hit[k] = _slab_hits(a[i[k]], b[i[k]], self.lo[j[k]] - grow, self.hi[j[k]] + grow)
        return i[hit], j[hit]

    def _box_overlaps(self, a: np.ndarray, b: np.ndarray, grow: float) -> tuple[np.ndarray, np.ndarray]:
        """The pairs ``(i, j)`` where the bounding box of segment ``a_i b_i`` overlaps obstacle ``j``'s bounding box
        grown by ``grow`` (every obstacle against every segment, in blocks of bounded memory): the candidates of the
        slab test for a few obstacles."""
        from apf.geometry import BLOCK_ELEMENTS

        lo, hi = self.lo - grow, self.hi + grow
        low, high = np.minimum(a, b), np.maximum(a, b)
        rows = max(1, BLOCK_ELEMENTS // (2 * lo.size))
        i, j = [np.zeros(0, dtype=int)], [np.zeros(0, dtype=int)]
        for r in range(0, len(a), rows):
            ii, jj = np.nonzero(np.all((low[r:r + rows, None] <= hi) & (high[r:r + rows, None] >= lo), axis=-1))
            i.append(ii + r)
            j.append(jj)
        return np.concatenate(i), np.concatenate(j)

    @functools.cached_property
    def _group_of(self) -> tuple[np.ndarray, np.ndarray]:
        """For every obstacle, its group's index in :attr:`groups` and its position in that group."""
        group, pos = np.empty(len(self.obstacles), dtype=int), np.empty(len(self.obstacles), dtype=int)
        for g, (_, _, idx) in enumerate(self.groups):
            group[idx], pos[idx] = g, np.arange(len(idx))
        return group, pos

    def _paired_distance(self, obs: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Distance along segment ``a_k b_k`` to obstacle ``obs_k`` (exact where > 0, <= 0 where they meet),
        ``(P,)``."""
        out = np.empty(len(obs))
        group, pos = self._group_of
        for g, (cls, items, _) in enumerate(self.groups):
            k = np.flatnonzero(group[obs] == g)
            if k.size:
                out[k] = cls.paired_segment_distance(items, pos[obs[k]], a[k], b[k])
        return out

    def point_test(self, clearance: float) -> Callable[[np.ndarray], bool]:
        """A fast test of one point ``(d,)``: ``True`` when it keeps ``clearance`` from every obstacle, for peers
        that ask point by point (OMPL's validity checker).

        Boxes and cylinders: their closed-form distances, vectorised over the group. Triangle surfaces (terrain,
        meshes): a sphere of radius ``clearance`` against a bounding-volume hierarchy of the triangles (coal, which
        answers one point ~3.5 times faster than a batched call of ours, ``comparisons/results/mesh_distance.md``);
        a point under a terrain or inside a mesh farther than the clearance from the surface passes (a peer that
        checks its motions finely cannot reach it without crossing the surface), as does every point when coal is
        not installed and the exact distance is slow.
        """
        tests = [_group_test(cls, items, clearance) for cls, items, _ in self.groups]
        return lambda p: all(t(p) for t in tests)

    # -- corridors and neighbourhoods -----------------------------------------------------------------------------
    def planes(self, a: np.ndarray, b: np.ndarray, clearance: float, max_planes: int,
               reach: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """Half-spaces ``N p >= e`` per segment that keep ``clearance`` from the obstacles near it (each type's
        :meth:`~apf.obstacles.base.Obstacle.planes`), the nearest ``max_planes`` of each type."""
        S, d = np.atleast_2d(a).shape
        per = [cls.planes(items, a, b, clearance, max_planes, reach) for cls, items, _ in self.groups]
        out = []
        for i in range(S):
            N = np.vstack([np.zeros((0, d))] + [p[i][0] for p in per])
            e = np.concatenate([np.zeros(0)] + [p[i][1] for p in per])
            out.append((N, e))
        return out

    def near(self, points: np.ndarray, reach: float) -> ObstacleSet:
        """The obstacles whose bounding box comes within ``reach`` of some point (a superset of those within
        ``reach``)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        if not self.obstacles or len(P) == 0:
            return ObstacleSet((), self.dimension)
        from scipy.spatial import cKDTree

        centre, half = 0.5 * (self.lo + self.hi), 0.5 * np.linalg.norm(self.hi - self.lo, axis=1)
        gap, _ = cKDTree(P).query(centre)
        spacing = float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1), initial=0.0))
        keep = np.flatnonzero(gap <= reach + half + spacing)
        return ObstacleSet([self.obstacles[i] for i in keep], self.dimension)


def _group_test(cls: type[Obstacle], items: Sequence[Obstacle], clearance: float) -> Callable[[np.ndarray], bool]:
    """One group's part of :meth:`ObstacleSet.point_test`."""
    c2 = clearance * clearance
    if cls.kind == "box":
        lo = np.array([o.bounding_box[0] for o in items])
        hi = np.array([o.bounding_box[1] for o in items])

        def keeps_boxes(p: np.ndarray) -> bool:
            gap = np.maximum(0.0, np.maximum(lo - p, p - hi))
            return bool(np.min(np.einsum("ij,ij->i", gap, gap)) >= c2) and (
                clearance > 0 or not np.any(np.all((p > lo) & (p < hi), axis=1)))
        return keeps_boxes
    if all(hasattr(o, "surface") for o in items):
        try:
            import coal
        except ImportError:
            coal = None
        if coal is not None and clearance > 0:
            models = []
            for o in items:
                assert hasattr(o, "surface")        # every item has one (above): a terrain or a mesh
                m = coal.BVHModelOBBRSS()
                V, F = o.surface.vertices, o.surface.faces
                m.beginModel(len(F), len(V))
                m.addVertices(np.asarray(V, dtype=float))
                m.addTriangles(np.asarray(F, dtype=np.int64))
                m.endModel()
                models.append(m)
            ball, eye, req = coal.Sphere(clearance), coal.Transform3s(), coal.CollisionRequest()

            def keeps_surfaces(p: np.ndarray) -> bool:
                tf = coal.Transform3s()
                tf.setTranslation(np.asarray(p, dtype=float))
                return not any(coal.collide(m, eye, ball, tf, req, coal.CollisionResult()) for m in models)
            return keeps_surfaces
    return lambda p: bool(cls.distance(items, np.asarray(p, dtype=float)[None])[0] >= clearance)


def _slab_hits(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether segment ``a_k b_k`` meets box ``[lo_k, hi_k]``, row by row, ``(P,)``."""
    V = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - a) / V, (hi - a) / V
    flat = V == 0
    inside = (a >= lo) & (a <= hi)
    t_in = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2)).max(axis=-1)
    t_out = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2)).min(axis=-1)
    hits: BoolArray = np.maximum(t_in, 0.0) <= np.minimum(t_out, 1.0)
    return hits
