"""Shared machinery of the planners: counted field evaluation, the exact-geometry judge, segment repair and
shortcutting. Private to :mod:`optplan.planners`."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

import apf
from apf.judge import Problem
from optplan.planners.result import PlannerResult, PlannerStatus

log = logging.getLogger(__name__)

"""Tolerance of the bounds check, metres (clearance is judged with no tolerance)."""


class Evaluator:
    """The safe zone's field at numpy points, counting evaluated points.

    Uses the field's named functions (``U_gradU`` at one point, its ``map`` over a batch, ``U``'s map for
    value-only batches) through CasADi function buffers, which the field keeps (:meth:`apf.Field.buffered`).
    """

    def __init__(self, safe_zone: apf.SafeZone, scene: apf.Scene):
        self.sz = safe_zone
        self.field = safe_zone.field
        self.u_safe = float(safe_zone.u_safe)
        self.scene = scene
        self.geometry = scene.geometry
        self.bmin, self.bmax = scene.flight_bounds_min.astype(float), scene.bounds_max.astype(float)
        self.clearance = float(scene.clearance)
        self.count = 0
        self._one = self.field.buffered("U_gradU", 1)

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
        fb = self.field.buffered("U_gradU", n)
        fb.arg[:] = P
        u, g = fb()
        return u[:, 0].copy(), g.copy()

    def values(self, P: np.ndarray) -> np.ndarray:
        """``U`` at the rows of ``P``."""
        n = len(P)
        self.count += n
        if n == 0:
            return np.zeros(0)
        fb = self.field.buffered("U", n)
        fb.arg[:] = P
        return np.asarray(fb()[0][:, 0]).copy()

    def clip(self, P: np.ndarray) -> np.ndarray:
        """``P`` clipped to the flight bounds."""
        return np.asarray(np.minimum(np.maximum(P, self.bmin), self.bmax))

    def point_clearance(self, P: np.ndarray) -> np.ndarray:
        """Exact signed distance of each row of ``P`` to the nearest obstacle, ``(n,)``."""
        return self.geometry.distance(np.atleast_2d(P))

    def segment_clearance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Exact clearance of segments ``a_i b_i`` (rows), shape ``(S,)``."""
        return self.geometry.segment_distance(a, b)

    def keeps(self, a: np.ndarray, b: np.ndarray, da: np.ndarray | None = None,
              db: np.ndarray | None = None) -> np.ndarray:
        """Whether each segment ``a_i b_i`` keeps what the judge asks (:func:`apf.judge_path`): the clearance from
        every obstacle, and ``ground_clearance`` from the terrain where that is more (exact), ``(S,)``. ``da``,
        ``db``: the ends' exact clearances when known."""
        ok = self.geometry.segments_keep(a, b, self.clearance, da, db)
        ground, ground_clearance = self.geometry.ground, self.scene.ground_clearance
        if ground and ground_clearance is not None and ground_clearance > self.clearance and ok.any():
            k = np.flatnonzero(ok)
            ok[k] = ground.segments_keep(a[k], b[k], ground_clearance)
        return ok

    def push_into_safe_zone(self, p: np.ndarray, max_push: int, max_move: float = 0.3
                            ) -> tuple[np.ndarray, bool, float, np.ndarray]:
        """Move ``p`` along ``-grad U`` (Newton steps onto the level set ``u_safe``, 10 % beyond, each at most
        ``max_move`` metres) until it is safe.

        Returns the point, whether it is in the safe zone, and ``U`` and ``grad U`` there.
        """
        for _ in range(max_push):
            u, g = self.one(p)
            if u <= self.u_safe:
                return p, True, u, g
            gn = math.sqrt(float(g @ g))
            if gn < 1e-12:
                return p, False, u, g
            p = self.clip(p - min(max_move, 1.1 * (u - self.u_safe) / gn + 1e-3) * g / gn)
        u, g = self.one(p)
        return p, bool(u <= self.u_safe), u, g


def dedupe(path: np.ndarray) -> np.ndarray:
    """Drop consecutive repeated points."""
    if len(path) < 2:
        return path
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12
    return path[keep]


def repair(ev: Evaluator, path: np.ndarray, rounds: int, max_push: int = 12, max_move: float = 0.3) -> np.ndarray:
    """Insert midpoints, pushed into the safe zone (:meth:`Evaluator.push_into_safe_zone`), into every segment that
    breaks what the judge asks (:meth:`Evaluator.keeps`: the clearance, and ``ground_clearance`` from terrain);
    repeat for up to ``rounds`` rounds. The end points are never moved."""
    for _ in range(rounds):
        bad = np.flatnonzero(~ev.keeps(path[:-1], path[1:]))
        if bad.size == 0 or len(path) > 5000:
            break
        pieces, last = [], 0
        for i in bad.tolist():
            m, *_ = ev.push_into_safe_zone(0.5 * (path[i] + path[i + 1]), max_push, max_move)
            pieces.append(path[last:i + 1])
            pieces.append(m[None, :])
            last = i + 1
        pieces.append(path[last:])
        path = dedupe(np.vstack(pieces))
    return path


def shortcut(ev: Evaluator, path: np.ndarray) -> np.ndarray:
    """Greedy exact-geometry shortcutting: from each kept point jump to the farthest later point whose straight
    segment keeps what the judge asks (:meth:`Evaluator.keeps`; never worse than the input, whose own segments are
    kept as fallback)."""
    out, i, n = [path[0]], 0, len(path)
    dist = ev.point_clearance(path)
    while i < n - 1:
        cand = np.arange(i + 1, n)
        ok = ev.keeps(np.repeat(path[i][None], len(cand), axis=0), path[cand], np.full(len(cand), dist[i]),
                      dist[cand])
        j = int(cand[np.flatnonzero(ok)].max()) if ok.any() else i + 1
        out.append(path[j])
        i = j
    return np.array(out)


@dataclass(frozen=True)
class Effort:
    """What one planner run cost."""

    iterations: int
    evaluations: int
    """Field evaluations (points)."""
    build_time_s: float
    solve_time_s: float


def finish(scene: apf.Scene, path: np.ndarray, status: PlannerStatus, *, planner: str, method: str, effort: Effort,
           extras: dict[str, Any] | None = None) -> PlannerResult:
    """The result, judged by exact geometry: a claimed success that collides, leaves the bounds or does not end
    exactly at the goal is turned into the matching failure status."""
    path = dedupe(np.atleast_2d(np.asarray(path, dtype=float)))
    extras = dict(extras or {})
    verdict = apf.judge_path(scene, path)
    clearance = verdict.min_clearance_m
    if status is PlannerStatus.OK:
        if not (np.array_equal(path[0], scene.start) and np.array_equal(path[-1], scene.goal)) or len(path) < 2:
            status = PlannerStatus.STUCK
            extras.setdefault("detail", "the path does not join the start to the goal")
        elif not verdict.ok:
            status = {Problem.CLEARANCE: PlannerStatus.CLEARANCE, Problem.GROUND: PlannerStatus.GROUND,
                      Problem.BOUNDS: PlannerStatus.OUT_OF_BOUNDS}[verdict.problem or Problem.BOUNDS]
            extras.setdefault("detail", verdict.detail)
    return PlannerResult(path=path, status=status, planner=planner, method=method, iterations=int(effort.iterations),
                         field_evaluations=int(effort.evaluations), build_time_s=float(effort.build_time_s),
                         solve_time_s=float(effort.solve_time_s), min_clearance_m=float(clearance), extras=extras)


class Clock:
    """Wall-clock budget of one run."""

    def __init__(self, limit_s: float):
        self.t0 = time.perf_counter()
        self.limit = float(limit_s)

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def over(self) -> bool:
        return self.elapsed() > self.limit

    def left(self) -> float:
        """Seconds left of the budget (negative when over)."""
        return self.limit - self.elapsed()
