"""Shared machinery of the planners: counted field evaluation, the exact-geometry judge, segment repair and
shortcutting. Private to :mod:`optplan.planners`."""

from __future__ import annotations

import logging
import threading
import time
import weakref

import casadi as ca
import numpy as np

import apf
from apf.geometry import BLOCK_ELEMENTS, nearest_box_distance, nearest_segment_box_distance
from optplan.planners.result import PlannerResult, PlannerStatus

log = logging.getLogger(__name__)

BOUNDS_TOL = 1e-9
"""Tolerance of the bounds check, metres (clearance is judged with no tolerance)."""


class FieldError(RuntimeError):
    """A CasADi evaluation failed (turned into :attr:`PlannerStatus.FIELD_ERROR` by the planners)."""


class _Buffered:
    """A CasADi function evaluated through its :class:`casadi.FunctionBuffer`: numpy arrays bound once to its
    inputs and outputs, so a call costs about a microsecond instead of the 20-60 us of ``Function.__call__``
    (argument checks and numpy <-> DM conversions). Inputs are written into :attr:`arg` in place; a matrix
    argument ``(d, n)`` is bound as a C-ordered ``(n, d)`` array (the same memory as CasADi's column-major)."""

    def __init__(self, fn: ca.Function, n: int, d: int):
        self.fn = fn
        self.arg = np.zeros((n, d))
        self.res = [np.zeros((n, fn.size1_out(k) * fn.size2_out(k) // n)) for k in range(fn.n_out())]
        self._buf, self._eval = fn.buffer()
        self._buf.set_arg(0, memoryview(self.arg))
        for k, r in enumerate(self.res):
            self._buf.set_res(k, memoryview(r))

    def __call__(self) -> list[np.ndarray]:
        self._eval()
        if self._buf.ret() != 0:
            raise FieldError(f"{self.fn.name()} returned {self._buf.ret()}")
        return self.res


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_CACHE_LOCK = threading.Lock()


def _buffered(field: apf.Field, name: str, n: int) -> _Buffered:
    """The buffered (mapped, for ``n > 1``) function ``name`` of ``field``, cached per field and thread."""
    key = (name, n, threading.get_ident())
    with _CACHE_LOCK:
        per_field = _CACHE.setdefault(field, {})
        fb = per_field.get(key)
    if fb is None:
        fn = getattr(field, name)
        fb = _Buffered(fn if n == 1 else fn.map(n), n, field.dimension)
        with _CACHE_LOCK:
            if len(per_field) > 256:            # bounded: MIP point counts vary
                per_field.clear()
            per_field[key] = fb
    return fb


class Evaluator:
    """The safe zone's field at numpy points, counting evaluated points.

    Uses the field's named functions (``U_gradU`` at one point, its ``map`` over a batch, ``U``'s map for
    value-only batches) through CasADi function buffers, cached per field (:class:`_Buffered`).
    """

    def __init__(self, safe_zone: apf.SafeZone, scene: apf.Scene):
        self.sz = safe_zone
        self.field = safe_zone.field
        self.u_safe = float(safe_zone.u_safe)
        self.scene = scene
        self.lo, self.hi = scene.lo, scene.hi
        self.bmin, self.bmax = scene.bounds_min.astype(float), scene.bounds_max.astype(float)
        self.count = 0
        self._one = _buffered(self.field, "U_gradU", 1)
        self._boxes = len(self.lo) > 0

    def one(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """``U`` and ``grad U`` at one point."""
        self.count += 1
        fb = self._one
        fb.arg[0] = p
        u, g = fb()
        return float(u[0, 0]), g[0].copy()

    def batch(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``U`` ``(n,)`` and ``grad U`` ``(n, d)`` at the rows of ``P``, in one call."""
        n = len(P)
        self.count += n
        if n == 0:
            return np.zeros(0), np.zeros((0, self.field.dimension))
        fb = _buffered(self.field, "U_gradU", n)
        fb.arg[:] = P
        u, g = fb()
        return u[:, 0].copy(), g.copy()

    def values(self, P: np.ndarray) -> np.ndarray:
        """``U`` at the rows of ``P``."""
        n = len(P)
        self.count += n
        if n == 0:
            return np.zeros(0)
        fb = _buffered(self.field, "U", n)
        fb.arg[:] = P
        return fb()[0][:, 0].copy()

    def clip(self, P: np.ndarray) -> np.ndarray:
        return np.clip(P, self.bmin, self.bmax)

    def point_clearance(self, P: np.ndarray) -> np.ndarray:
        """Exact signed distance of each row of ``P`` to the nearest box, ``(n,)``."""
        P = np.atleast_2d(P)
        if not self._boxes:
            return np.full(len(P), np.inf)
        return nearest_box_distance(P, self.lo, self.hi)

    def segment_clearance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Exact clearance of segments ``a_i b_i`` (rows), shape ``(S,)``."""
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        if not self._boxes or len(a) == 0:
            return np.full(len(a), np.inf)
        return nearest_segment_box_distance(a, b, self.lo, self.hi)

    def segments_keep(self, a: np.ndarray, b: np.ndarray, clearance: float,
                      da: np.ndarray | None = None, db: np.ndarray | None = None) -> np.ndarray:
        """Whether each segment ``a_i b_i`` keeps ``clearance`` from every box (exact, no tolerance), ``(S,)``.

        Sufficient certificates spare the exact segment test. Kept: the point clearances ``d_a, d_b`` of the
        ends and the length ``L`` satisfy ``(d_a + d_b - L) / 2 >= clearance`` (the signed distance to the boxes
        is 1-Lipschitz, so that bounds it along the whole segment), or the segment misses every box grown by
        ``clearance`` (plus 1 nm) as a closed axis-aligned box (a point outside it is farther than the clearance
        along one axis). Broken: an end is closer than ``clearance``, or the segment meets a box grown by
        ``clearance / sqrt(d)`` (less 1 nm) as an axis-aligned box (every point of that is closer than the
        clearance). Only the remaining segments get the exact test (:func:`apf.geometry.nearest_segment_box_distance`).
        """
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        if not self._boxes:
            return np.ones(len(a), dtype=bool)
        da = self.point_clearance(a) if da is None else da
        db = self.point_clearance(b) if db is None else db
        ok = 0.5 * (da + db - np.linalg.norm(b - a, axis=1)) >= clearance
        rest = np.flatnonzero(~ok & (np.minimum(da, db) >= clearance))
        if rest.size:
            miss = _misses_boxes(a[rest], b[rest], self.lo - clearance - 1e-9, self.hi + clearance + 1e-9)
            ok[rest[miss]] = True
            rest = rest[~miss]
        if rest.size:
            inner = max(clearance / np.sqrt(self.lo.shape[1]) - 1e-9, 0.0)
            rest = rest[_misses_boxes(a[rest], b[rest], self.lo - inner, self.hi + inner)]
        if rest.size:
            ok[rest] = self.segment_clearance(a[rest], b[rest]) >= clearance
        return ok

    def push_into_safe_zone(self, p: np.ndarray, max_push: int) -> tuple[np.ndarray, bool, float, np.ndarray]:
        """Move ``p`` along ``-grad U`` (Newton steps onto the level set ``u_safe``, 10 % beyond) until it is safe.

        Returns the point, whether it is in the safe zone, and ``U`` and ``grad U`` there.
        """
        for _ in range(max_push):
            u, g = self.one(p)
            if u <= self.u_safe:
                return p, True, u, g
            gn = float(np.sqrt(g @ g))
            if gn < 1e-12:
                return p, False, u, g
            p = self.clip(p - min(0.3, 1.1 * (u - self.u_safe) / gn + 1e-3) * g / gn)
        u, g = self.one(p)
        return p, bool(u <= self.u_safe), u, g


def _misses_boxes(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether each segment ``a_i b_i`` misses every closed box ``[lo_j, hi_j]`` (slab test), ``(S,)``; in blocks of
    bounded memory, each against only the boxes that overlap the bounding box of its segments."""
    out = np.ones(len(a), dtype=bool)
    rows = max(1, BLOCK_ELEMENTS // (8 * lo.size))
    for r in range(0, len(a), rows):
        A, B = a[r:r + rows], b[r:r + rows]
        near = np.all((lo <= np.maximum(A, B).max(axis=0)) & (hi >= np.minimum(A, B).min(axis=0)), axis=1)
        if near.any():
            out[r:r + rows] = _slab_misses(A, B, lo[near], hi[near])
    return out


def _slab_misses(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    A, V = a[:, None, :], (b - a)[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo[None] - A) / V, (hi[None] - A) / V
    flat = V == 0
    inside = (A >= lo[None]) & (A <= hi[None])
    t_in = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2)).max(axis=-1)
    t_out = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2)).min(axis=-1)
    hits = np.maximum(t_in, 0.0) <= np.minimum(t_out, 1.0)
    return ~hits.any(axis=1)


def dedupe(path: np.ndarray) -> np.ndarray:
    """Drop consecutive repeated points."""
    if len(path) < 2:
        return path
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12
    return path[keep]


def repair(ev: Evaluator, path: np.ndarray, clearance: float, rounds: int, max_push: int = 12) -> np.ndarray:
    """Insert midpoints, pushed into the safe zone, into every segment that comes closer than ``clearance`` to a
    box (exact geometry); repeat for up to ``rounds`` rounds. The end points are never moved."""
    for _ in range(rounds):
        bad = np.flatnonzero(~ev.segments_keep(path[:-1], path[1:], clearance))
        if bad.size == 0 or len(path) > 5000:
            break
        pieces, last = [], 0
        for i in bad:
            m, *_ = ev.push_into_safe_zone(0.5 * (path[i] + path[i + 1]), max_push)
            pieces.append(path[last:i + 1])
            pieces.append(m[None, :])
            last = i + 1
        pieces.append(path[last:])
        path = dedupe(np.vstack(pieces))
    return path


def shortcut(ev: Evaluator, path: np.ndarray, clearance: float) -> np.ndarray:
    """Greedy exact-geometry shortcutting: from each kept point jump to the farthest later point whose straight
    segment keeps ``clearance`` (never worse than the input, whose own segments are kept as fallback)."""
    out, i, n = [path[0]], 0, len(path)
    dist = ev.point_clearance(path)
    while i < n - 1:
        cand = np.arange(i + 1, n)
        ok = ev.segments_keep(np.repeat(path[i][None], len(cand), axis=0), path[cand], clearance,
                              np.full(len(cand), dist[i]), dist[cand])
        j = int(cand[np.flatnonzero(ok)].max()) if ok.any() else i + 1
        out.append(path[j])
        i = j
    return np.array(out)


def finish(scene: apf.Scene, path: np.ndarray, status: PlannerStatus, *, planner: str, method: str,
           iterations: int, evaluations: int, build_time_s: float, solve_time_s: float,
           extras: dict | None = None) -> PlannerResult:
    """The result, judged by exact geometry: a claimed success that collides, leaves the bounds or does not end
    exactly at the goal is turned into the matching failure status."""
    path = dedupe(np.atleast_2d(np.asarray(path, dtype=float)))
    extras = dict(extras or {})
    clearance = apf.path_min_clearance(path, scene.lo, scene.hi) if len(scene.obstacles) else float("inf")
    if status is PlannerStatus.OK:
        if not (np.array_equal(path[0], scene.start) and np.array_equal(path[-1], scene.goal)) or len(path) < 2:
            status = PlannerStatus.STUCK
            extras.setdefault("detail", "the path does not join the start to the goal")
        elif not apf.inside_bounds(path, scene.bounds_min, scene.bounds_max, BOUNDS_TOL):
            status = PlannerStatus.OUT_OF_BOUNDS
        elif clearance < scene.clearance:
            status = PlannerStatus.CLEARANCE
            extras.setdefault("detail", f"a segment keeps only {clearance:.4f} m, {scene.clearance} m required")
    return PlannerResult(path=path, status=status, planner=planner, method=method, iterations=int(iterations),
                         field_evaluations=int(evaluations), build_time_s=float(build_time_s),
                         solve_time_s=float(solve_time_s), min_clearance_m=float(clearance), extras=extras)


class Clock:
    """Wall-clock budget of one run."""

    def __init__(self, limit_s: float):
        self.t0 = time.perf_counter()
        self.limit = float(limit_s)

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def over(self) -> bool:
        return self.elapsed() > self.limit
