"""The fallback that does not get stuck: a shortest-path search on a grid of the safe zone.

Problem: find a polyline from start to goal through the safe zone ``U <= u_safe`` whose segments keep the
clearance (exact geometry), or report that none exists at the grid's resolution.

Method: grid nodes at the cell centres of the bounds (spacing ``r``, raised so the grid has at most
``max_cells``); a node is free when the field is in the safe zone. Two neighbouring
free nodes (8-connected in 2-D, 26 in 3-D) are joined when the exact point clearances ``c_a, c_b`` of the two
satisfy ``min(c_a, c_b) - L / 2 >= clearance`` (distance is 1-Lipschitz, so the whole edge of length ``L`` keeps
the clearance). Start and goal join the free nodes within a few cells whose straight segment keeps the
clearance. Dijkstra's algorithm (``scipy.sparse.csgraph``) is resolution-complete on this graph. The safe zone is
conservative (it begins up to a few decimetres beyond the clearance at faces, ``apf.clearance``), so a narrow
passage that keeps the clearance, a window in a wall, can be closed in it: when the goal is in no component of the
start, the search runs again with every node whose exact clearance admits its edges counted free (the metric free
space at the clearance, ``free_space = "exact clearance"`` in the extras), and only a goal unreachable there too
ends with :attr:`PlannerStatus.UNREACHABLE`. The route is then shortened by greedy exact-geometry shortcuts.

Memory and time grow with the nodes plus the obstacles, not their product: the field and the clearances are laid
onto the grid obstacle by obstacle, each only onto the block of nodes near it (``apf/grid.py``).
The run's wall-time budget (``SearchSettings.time_limit_s``) is checked between boxes and between stages, and ends
the run with :attr:`PlannerStatus.TIME_LIMIT`.
"""

from __future__ import annotations

import itertools
import logging

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

import apf
from apf.grid import grid_clearance, grid_field
from optplan.planners._core import Clock, Evaluator, finish, shortcut
from optplan.planners.result import PlannerResult, PlannerStatus
from optplan.planners.settings import SearchSettings

__all__ = ["plan_search"]

log = logging.getLogger(__name__)

_MIN_CELLS_ACROSS = 8


def plan_search(scene: apf.Scene, safe_zone: apf.SafeZone, settings: SearchSettings, *, planner: str = "search",
                build_time_s: float = 0.0) -> PlannerResult:
    """Plan with the grid search; see the module docstring."""
    s = settings
    ev = Evaluator(safe_zone, scene)
    clock = Clock(s.time_limit_s)
    c = scene.clearance
    start, goal = scene.start.astype(float), scene.goal.astype(float)
    d = scene.dimension
    extras: dict = {}

    def done(path: np.ndarray, status: PlannerStatus, detail: str = "", iterations: int = 0) -> PlannerResult:
        if detail:
            extras["detail"] = detail
        return finish(scene, path, status, planner=planner, method="search", iterations=iterations,
                      evaluations=ev.count, build_time_s=build_time_s, solve_time_s=clock.elapsed(), extras=extras)

    if ev.segments_keep(start, goal, c)[0]:
        return done(np.vstack([start, goal]), PlannerStatus.OK)
    low = scene.flight_bounds_min
    extent = scene.bounds_max - low
    # at least _MIN_CELLS_ACROSS cells across the smallest side (a centimetre-sized scene gets a fine grid), at
    # most max_cells in all
    r = max(min(s.resolution_m, float(np.min(extent)) / _MIN_CELLS_ACROSS),
            float(np.prod(extent) / s.max_cells) ** (1.0 / d))
    shape = tuple(max(1, int(np.floor(e / r))) for e in extent)
    axes = [low[k] + (np.arange(shape[k]) + 0.5) * extent[k] / shape[k] for k in range(d)]
    spacing = extent / np.array(shape)
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
    extras["resolution_m"] = spacing.round(4).tolist()
    extras["cells"] = int(len(nodes))
    over = f"{s.time_limit_s} s spent on the grid"
    u_grid, tail = grid_field(safe_zone, axes, clock.over)
    if clock.over():
        return done(start[None], PlannerStatus.TIME_LIMIT, over + " (field)")
    free = (u_grid + tail <= ev.u_safe).reshape(-1)
    ev.count += len(nodes)
    # the edge test needs a node's clearance only up to c + half the longest edge: beyond that "inf" is as good
    clear = grid_clearance(scene.geometry, axes, c + 0.5 * float(np.linalg.norm(spacing)) + 1e-6, clock.over,
                           floor=c)
    clear = clear.reshape(-1)
    if clock.over():
        return done(start[None], PlannerStatus.TIME_LIMIT, over + " (clearance)")

    def route_through(free_nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Dijkstra from the start over the free nodes; distances, predecessors, edge count."""
        ids = np.arange(len(nodes)).reshape(shape)
        rows, cols, wts = [], [], []
        for off in itertools.product((-1, 0, 1), repeat=d):
            if off <= (0,) * d or clock.over():                      # each undirected neighbour offset once
                continue
            src = tuple(slice(max(0, -o), n - max(0, o)) for o, n in zip(off, shape, strict=True))
            dst = tuple(slice(max(0, o), n - max(0, -o)) for o, n in zip(off, shape, strict=True))
            a, b = ids[src].ravel(), ids[dst].ravel()
            length = float(np.linalg.norm(np.array(off) * spacing))
            ok = free_nodes[a] & free_nodes[b] & (np.minimum(clear[a], clear[b]) - 0.5 * length >= c)
            rows.append(a[ok])
            cols.append(b[ok])
            wts.append(np.full(int(ok.sum()), length))
        n = len(nodes)
        reach = s.connect_cells * float(np.max(spacing))
        for end_id, p in ((n, start), (n + 1, goal)):
            near = np.flatnonzero(free_nodes & (np.linalg.norm(nodes - p, axis=1) <= reach))
            if near.size:
                near = near[ev.segments_keep(np.repeat(p[None], near.size, axis=0), nodes[near], c)]
            rows.append(np.full(near.size, end_id))
            cols.append(near)
            wts.append(np.linalg.norm(nodes[near] - p, axis=1) + 1e-12)
        R, C, W = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
        graph = coo_matrix((W, (R, C)), shape=(n + 2, n + 2)).tocsr()
        dist, pred = dijkstra(graph, directed=False, indices=n, return_predecessors=True)
        return dist, pred, int(len(W))

    n = len(nodes)
    s_id, g_id = n, n + 1
    extras["free_space"] = "safe zone"
    dist, pred, extras["edges"] = route_through(free)
    if not np.isfinite(dist[g_id]) and not clock.over():
        log.info("search: the safe zone does not join start and goal; searching the exact clearance")
        extras["free_space"] = "exact clearance"
        dist, pred, extras["edges"] = route_through(np.ones(n, dtype=bool))
    if clock.over():
        return done(start[None], PlannerStatus.TIME_LIMIT, over)
    if not np.isfinite(dist[g_id]):
        return done(start[None], PlannerStatus.UNREACHABLE,
                    f"the goal is in no component of the start on a {spacing.round(3).tolist()} m grid, neither in "
                    f"the safe zone ({int(free.sum())} of {n} cells free) nor at the exact clearance")
    route, k = [g_id], g_id
    while k != s_id:
        k = int(pred[k])
        route.append(k)
    route = route[::-1]
    pts = np.vstack([start, nodes[route[1:-1]], goal])
    extras["route_nodes"] = len(pts)
    if s.shortcut:
        pts = shortcut(ev, pts, c)
    return done(pts, PlannerStatus.OK, iterations=len(route))
