"""The fallback that does not get stuck: a lazy roadmap on a low-dispersion sequence, edges certified exactly.

Problem: find a polyline from start to goal inside the flight bounds whose segments keep the clearance (exact
geometry), or report that none was found down to the roadmap's finest resolution.

Method (a lazy PRM on deterministic samples; Bohlin & Kavraki 2000, Janson, Ichter & Pavone 2018):

1. Nodes are the first ``n`` points of the Halton sequence (bases 2, 3, 5) scaled onto the flight bounds; a node is
   kept when its exact distance ``d`` to every obstacle is at least the clearance. Start and goal are nodes too.
2. Nodes closer than ``r_n = radius_factor * (V / n)^(1/d)`` (``V`` the bounds' volume) are joined (start and goal:
   within ``2 r_n``). An edge of length ``L`` is certified free without any test when
   ``(d_a + d_b - L) / 2 >= clearance`` (distance is 1-Lipschitz); the others are left unchecked.
3. Lazy search: Dijkstra's algorithm (``scipy.sparse.csgraph``) on the edges not known to collide; the unchecked
   edges of the shortest route get the exact segment test (:meth:`apf.ObstacleSet.segments_keep`) in one batch; the
   ones that break the clearance are dropped, and the search repeats until a route is all certified.
4. When no route is left, ``n`` doubles (the sequence's prefix stays, so every node and checked edge is kept) and
   ``r_n`` shrinks; the run ends with :attr:`PlannerStatus.UNREACHABLE` when ``n`` would exceed ``max_nodes`` or
   ``r_n`` fall below ``resolution_m``. After the first route, ``n`` doubles up to ``refine_rounds`` more times
   while a round shortens the route by ``refine_gain`` and the route is longer than ``refine_above`` times the
   straight line from start to goal (the first roadmap's route may take a long way round a dense
   forest: 1.21-1.34 times the shortest on the 1,000-pillar forests of ``comparisons/suites/clutter.yaml``, 1.06-1.08
   after one round); the shortest route found is returned.

Resolution-complete: the largest empty ball among the first ``n`` Halton points of a box of volume ``V`` (their
dispersion ``delta_n``) measures at most ``1.4 (V / n)^(1/d)`` for ``n`` from 256 to 16,384 in 2-D and 3-D
(``tests/optplan/planners/test_search.py``), so ``r_n > 2 delta_n`` and every path that keeps ``clearance + r_n`` is
found: points along it ``r_n - 2 delta_n`` apart each have a node within ``delta_n``, consecutive ones are within
``r_n`` of each other, and the edge between them stays in the path's tube of radius ``r_n``, so it keeps the
clearance. The work follows the free space's difficulty, not its volume: open space is crossed by
the first few hundred nodes and long certified edges, and ``n`` doubles only while the narrow parts are unresolved.
Terrain (the ground) is kept at ``max(clearance, ground_clearance)`` like the judge asks. The route is then
shortened in the exact free space (:mod:`optplan.planners.shorten`, by :func:`optplan.planners.plan_path`).

Planar scenes: when every obstacle is a vertical prism (boxes, cylinders) as tall as the flight band
(:meth:`apf.ObstacleSet.spans`), a point's distance to the obstacles does not depend on its height inside the band,
so the roadmap is drawn in the plane (2-D Halton points at the start's height, ``d = 2`` in ``r_n``, the same
guarantees in the plane), and the route's height is made linear in its horizontal length from the start's to the
goal's; every exact test made at the start's height holds at every height of the band. A forest of full-height
pillars needs far fewer nodes so (:func:`_lifted`).

The run's wall-time budget (``SearchSettings.time_limit_s``) is checked between rounds and ends the run with
:attr:`PlannerStatus.TIME_LIMIT`.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

import apf
from optplan.planners._core import Clock, Effort, Evaluator, finish
from optplan.planners.registry import Planner
from optplan.planners.result import PlannerResult, PlannerStatus
from optplan.planners.settings import SearchSettings

__all__ = ["plan_search", "halton"]

log = logging.getLogger(__name__)

_PRIMES = (2, 3, 5)


def halton(first: int, count: int, dimension: int) -> np.ndarray:
    """Points ``first .. first + count - 1`` of the Halton sequence in ``[0, 1)^dimension`` (bases 2, 3, 5),
    ``(count, dimension)``: the radical inverse of the index in each base."""
    index = np.arange(first, first + count, dtype=np.int64)
    out = np.zeros((count, dimension))
    for k, base in enumerate(_PRIMES[:dimension]):
        i, f = index.copy(), 1.0 / base
        while np.any(i > 0):
            out[:, k] += f * (i % base)
            i //= base
            f /= base
    return out


class _Roadmap:
    """Nodes (start 0, goal 1, then the free Halton points) with their exact clearances, and the edges whose exact
    test has been made, kept across rounds."""

    def __init__(self, ev: Evaluator, start: np.ndarray, goal: np.ndarray, plane_z: float | None = None):
        self.ev = ev
        self.plane_z = plane_z
        self.points = np.vstack([start, goal])
        if plane_z is not None:
            self.points[:, 2] = plane_z
        self.clear = ev.point_clearance(self.points)
        self.drawn = 0
        self.known: dict[tuple[int, int], bool] = {}

    def grow(self, n: int) -> None:
        """Draw the sequence up to ``n`` points and keep the free ones (at height ``plane_z`` when planar)."""
        low, high = self.ev.bmin, self.ev.bmax
        if self.plane_z is not None:
            low, high = low[:2], high[:2]
        new = low + halton(self.drawn + 1, n - self.drawn, len(low)) * (high - low)
        if self.plane_z is not None:
            new = np.column_stack([new, np.full(len(new), self.plane_z)])
        d = self.ev.point_clearance(new)
        keep = d >= self.ev.clearance
        self.points = np.vstack([self.points, new[keep]])
        self.clear = np.concatenate([self.clear, d[keep]])
        self.drawn = n

    def edges(self, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Node pairs within ``radius`` (start and goal: within ``2 radius``), their lengths and whether each is
        certified free by the Lipschitz bound."""
        tree = cKDTree(self.points)
        pairs = tree.query_pairs(radius, output_type="ndarray")
        ends = [np.array([[e, j] for j in tree.query_ball_point(self.points[e], 2 * radius) if j > 1], dtype=int)
                .reshape(-1, 2) for e in (0, 1)]
        pairs = np.vstack([pairs[(pairs[:, 0] > 1)], *ends])            # each pair (i, j) with i < j
        i, j = np.divmod(np.unique(_keys(pairs[:, 0], pairs[:, 1])), 1 << 32)   # np.unique(axis=0)'s rows, faster
        length = np.linalg.norm(self.points[i] - self.points[j], axis=1)
        sure = 0.5 * (self.clear[i] + self.clear[j] - length) >= self.ev.clearance
        return i, j, length, sure

    def check(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Exact test of edges ``(i_k, j_k)``, remembered."""
        todo = [k for k in range(len(i)) if (int(i[k]), int(j[k])) not in self.known]
        if todo:
            t = np.array(todo)
            ok = self.ev.keeps(self.points[i[t]], self.points[j[t]], self.clear[i[t]], self.clear[j[t]])
            for k, v in zip(t, ok, strict=True):
                self.known[(int(i[k]), int(j[k]))] = bool(v)
        return np.array([self.known[(int(a), int(b))] for a, b in zip(i, j, strict=True)], dtype=bool)


def _tree(n: int, i: np.ndarray, j: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dijkstra from node 0 over the edges given: distances and predecessors (``-9999``: none)."""
    graph = coo_matrix((w, (i, j)), shape=(n, n)).tocsr()
    dist, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    return np.asarray(dist), np.asarray(pred)


def _lazy_route(road: _Roadmap, radius: float, clock: Clock) -> tuple[list[int] | None, int]:
    """Step 3 of the module docstring on the roadmap's current nodes: a certified route, or ``None``; and the
    number of searches made. Each search certifies, in one batch, every unchecked edge of its shortest-path tree
    that ends no farther than the goal (the edges the next routes would take), not only the route's own."""
    i, j, w, sure = road.edges(radius)
    alive = np.ones(len(i), dtype=bool)
    searches = 0
    while not clock.over():
        searches += 1
        live = np.flatnonzero(alive)
        keys = _keys(i[live], j[live])
        dist, pred = _tree(len(road.points), i[live], j[live], w[live])
        if not np.isfinite(dist[1]):
            return None, searches
        v = np.flatnonzero((pred >= 0) & (dist <= dist[1]))
        a, b = np.minimum(v, pred[v]), np.maximum(v, pred[v])
        k = live[np.searchsorted(keys, _keys(a, b))]
        unsure = k[~sure[k]]
        if unsure.size:
            ok = road.check(i[unsure], j[unsure])
            sure[unsure[ok]] = True
            alive[unsure[~ok]] = False
        route = _trace(pred)      # certified when every edge is: always so when the tree had no unchecked edge
        a, b = np.minimum(route[:-1], route[1:]), np.maximum(route[:-1], route[1:])
        if sure[live[np.searchsorted(keys, _keys(a, b))]].all():
            return route, searches
    return None, searches


def _trace(pred: np.ndarray) -> list[int]:
    """The route from node 0 to node 1 along Dijkstra's predecessors."""
    route, k = [1], 1
    while k != 0:
        k = int(pred[k])
        route.append(k)
    return route[::-1]


def _lifted(route: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """A planar route (every point at the start's height) from ``start`` to ``goal``, its height linear in its
    horizontal length: every point stays between the two heights, where the planar distances hold."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route[:, :2], axis=0), axis=1))])
    out = route.copy()
    out[:, 2] = start[2] + (goal[2] - start[2]) * s / max(s[-1], 1e-300)
    out[0], out[-1] = start, goal
    return out


def _keys(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    return np.asarray(i, dtype=np.int64) * (1 << 32) + np.asarray(j, dtype=np.int64)


def plan_search(scene: apf.Scene, safe_zone: apf.SafeZone, settings: SearchSettings, *, planner: str = "search",
                build_time_s: float = 0.0) -> PlannerResult:
    """Plan with the lazy roadmap; see the module docstring."""
    s = settings
    ev = Evaluator(safe_zone, scene)
    clock = Clock(s.time_limit_s)
    start, goal = scene.start.astype(float), scene.goal.astype(float)
    extras: dict[str, Any] = {}

    def done(path: np.ndarray, status: PlannerStatus, detail: str = "", iterations: int = 0) -> PlannerResult:
        if detail:
            extras["detail"] = detail
        return finish(scene, path, status, planner=planner, method="search",
                      effort=Effort(iterations, ev.count, build_time_s, clock.elapsed()), extras=extras)

    if ev.keeps(start[None], goal[None])[0]:
        return done(np.vstack([start, goal]), PlannerStatus.OK)
    planar = scene.geometry.spans(float(ev.bmin[2]), float(ev.bmax[2])) if scene.dimension == 3 else False
    extras["planar"] = planar
    road = _Roadmap(ev, start, goal, float(start[2]) if planar else None)
    best, searches = _refined_route(road, scene, s, clock, extras, 2 if planar else scene.dimension)
    extras["exact_edge_tests"] = len(road.known)
    if best is not None:
        return done(_lifted(best, start, goal) if planar else best, PlannerStatus.OK, iterations=searches)
    if clock.over():
        return done(start[None], PlannerStatus.TIME_LIMIT, f"{s.time_limit_s} s spent on the roadmap",
                    iterations=searches)
    return done(start[None], PlannerStatus.UNREACHABLE,
                f"no route on a roadmap of {extras['nodes']} nodes (radius {extras['radius_m']} m, the finest "
                f"allowed): the goal is in no component of the start at that resolution", iterations=searches)


def _refined_route(road: _Roadmap, scene: apf.Scene, s: SearchSettings, clock: Clock, extras: dict[str, Any],
                   d: int) -> tuple[np.ndarray | None, int]:
    """The roadmap doubled from ``s.first_nodes`` until it holds a route (down to the finest radius), then while
    doubling it again shortens the route enough (``refine_rounds``, ``refine_gain``, ``refine_above``); the best
    route's points (None without one) and the searches made. The last roadmap's size goes into ``extras``."""
    n, searches = s.first_nodes, 0
    volume = float(np.prod((road.ev.bmax - road.ev.bmin)[:d]))
    finest = s.resolution_m or 0.5 * scene.clearance
    best, best_length, rounds = None, np.inf, 0
    straight = float(np.linalg.norm(scene.goal.astype(float) - scene.start.astype(float)))
    while n <= s.max_nodes and not clock.over():
        radius = s.radius_factor * (volume / n) ** (1.0 / d)
        if radius < finest and n > s.first_nodes:
            break
        road.grow(n)
        route, k = _lazy_route(road, radius, clock)
        searches += k
        roadmap = {"nodes": int(n), "free_nodes": int(len(road.points) - 2), "radius_m": round(radius, 4)}
        if route is None:
            if best is not None:
                break               # the finer roadmap lost the route's long edges: keep the coarser route
            extras.update(roadmap)
            log.debug("search: no route with %d nodes (radius %.3g m); doubling", n, radius)
        else:
            points = road.points[route]
            length = apf.geometry.path_length(points)
            gained = best is None or length < (1 - s.refine_gain) * best_length
            if best is None or length < best_length:
                best, best_length = points, length
                extras.update(roadmap)
            if not gained or rounds >= s.refine_rounds or length <= s.refine_above * straight:
                break
            rounds += 1
            log.debug("search: a route with %d nodes; refining", n)
        n *= 2
    return best, searches


PLANNER = Planner(SearchSettings, plan_search)
"""The lazy roadmap search (a line of :data:`optplan.planners.registry.METHODS`)."""
