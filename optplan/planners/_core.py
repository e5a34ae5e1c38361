"""Shared machinery of the planners: counted field evaluation, the exact-geometry judge, segment repair and
shortcutting. Private to :mod:`optplan.planners`."""

from __future__ import annotations

import logging
import time

import casadi as ca
import numpy as np

import apf
from optplan.planners.result import PlannerResult, PlannerStatus

log = logging.getLogger(__name__)

BOUNDS_TOL = 1e-9
"""Tolerance of the bounds check, metres (clearance is judged with no tolerance)."""


class FieldError(RuntimeError):
    """A CasADi evaluation failed (turned into :attr:`PlannerStatus.FIELD_ERROR` by the planners)."""


class Evaluator:
    """The safe zone's field at numpy points, counting evaluated points.

    Uses the field's named functions: ``U_gradU`` at one point, its ``map`` over a batch, ``values`` for
    value-only batches.
    """

    def __init__(self, safe_zone: apf.SafeZone, scene: apf.Scene):
        self.sz = safe_zone
        self.field = safe_zone.field
        self.u_safe = float(safe_zone.u_safe)
        self.scene = scene
        self.lo, self.hi = scene.lo, scene.hi
        self.bmin, self.bmax = scene.bounds_min.astype(float), scene.bounds_max.astype(float)
        self.count = 0
        self._maps: dict[int, ca.Function] = {}

    def one(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """``U`` and ``grad U`` at one point."""
        self.count += 1
        try:
            u, g = self.field.U_gradU(p)
        except RuntimeError as e:
            raise FieldError(str(e)) from e
        return float(u), np.asarray(g).reshape(-1)

    def batch(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``U`` ``(n,)`` and ``grad U`` ``(n, d)`` at the rows of ``P``, in one call."""
        n = len(P)
        self.count += n
        if n not in self._maps:
            self._maps[n] = self.field.U_gradU.map(n)
        try:
            u, g = self._maps[n](P.T)
        except RuntimeError as e:
            raise FieldError(str(e)) from e
        return np.asarray(u).reshape(-1), np.asarray(g).T

    def values(self, P: np.ndarray) -> np.ndarray:
        """``U`` at the rows of ``P``."""
        self.count += len(P)
        try:
            return self.field.values(P)
        except RuntimeError as e:
            raise FieldError(str(e)) from e

    def clip(self, P: np.ndarray) -> np.ndarray:
        return np.clip(P, self.bmin, self.bmax)

    def segment_clearance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Exact clearance of segments ``a_i b_i`` (rows), shape ``(S,)``."""
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        if len(self.lo) == 0:
            return np.full(len(a), np.inf)
        return apf.segment_box_distance(a, b, self.lo, self.hi).min(axis=1)

    def push_into_safe_zone(self, p: np.ndarray, max_push: int) -> tuple[np.ndarray, bool, float, np.ndarray]:
        """Move ``p`` along ``-grad U`` (Newton steps onto the level set ``u_safe``, 10 % beyond) until it is safe.

        Returns the point, whether it is in the safe zone, and ``U`` and ``grad U`` there.
        """
        for _ in range(max_push):
            u, g = self.one(p)
            if u <= self.u_safe:
                return p, True, u, g
            gn = float(np.linalg.norm(g))
            if gn < 1e-12:
                return p, False, u, g
            p = self.clip(p - min(0.3, 1.1 * (u - self.u_safe) / gn + 1e-3) * g / gn)
        u, g = self.one(p)
        return p, bool(u <= self.u_safe), u, g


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
        seg = ev.segment_clearance(path[:-1], path[1:])
        bad = np.flatnonzero(seg < clearance)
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
    while i < n - 1:
        cand = np.arange(i + 1, n)
        ok = ev.segment_clearance(np.repeat(path[i][None], len(cand), axis=0), path[cand]) >= clearance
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
    if len(scene.obstacles):
        clearance = apf.path_min_clearance(path, scene.lo, scene.hi)
    else:
        clearance = float("inf")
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
