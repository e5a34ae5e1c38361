"""The paper's algorithm of staying in the safe zone (its figures 8-11), built point by point.

Problem: find a polyline ``p_0 = start, ..., p_K = goal`` whose points lie in the safe zone
``U(p) <= u_safe`` of the grown boxes (which implies the metric clearance, :mod:`apf.clearance`) and whose
segments keep the clearance by exact geometry.

Method: from ``p_k`` step a distance ``h`` towards the goal. When the candidate leaves the safe zone, take the
normalised gradient ``n`` there and move perpendicular to it instead -- along the goal direction projected onto the
plane normal to ``n`` -- while being pushed back along ``-n`` until the point is safe again; then carry on towards
the goal. When that projection vanishes (head-on), a consistent sense is chosen: the walk turns the same way
around the obstacle (``n`` turned by +-90 degrees in the horizontal plane) and keeps that sense until it is
closer to the goal than where it met the obstacle (a bug-style leave rule, ``SZSettings.follow_boundary``; off,
the walk is the paper's plain greedy slide). The rule is for walls: where the normal is tilted more than
``SZSettings.wall_tilt_deg`` from the horizontal (ground, a slope, the top of an obstacle) the walk slides
greedily, over it, as a horizontal turn there would lead it along a ridge instead of across. Near the goal the
straight segment to it is tried with exact geometry. The walk stops as stuck (no progress towards the goal for a
bounded detour), oscillating (the same places revisited) or at its iteration and time caps (also as soon as the time
left cannot cover the distance left at its pace so far); it never loops forever. On a hop longer than
``SZSettings.steps_per_hop`` steps every length of the walk grows in proportion (its step, tolerances, detour and
push-back moves), so a kilometre hop over terrain is walked in about as many steps as a 200 m one.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

import apf
from apf.errors import FieldError
from optplan.planners._core import Clock, Effort, Evaluator, finish, repair
from optplan.planners.registry import Planner
from optplan.planners.result import PlannerResult, PlannerStatus
from optplan.planners.settings import SZSettings

__all__ = ["plan_sz"]

log = logging.getLogger(__name__)

_FORECAST_EVERY = 10
"""Every this many steps the walk checks that its budget can still cover the distance left to the goal, at no more
than a step per ``step`` metres and its mean time per step so far; a walk that cannot finish in time stops at once
with :attr:`PlannerStatus.TIME_LIMIT` (among a thousand boxes a field evaluation costs a millisecond)."""


def _norm(v: np.ndarray) -> float:
    """Euclidean norm of one short vector (a tenth of ``np.linalg.norm``'s overhead, which a walk pays per step)."""
    return math.sqrt(float(v @ v))


def _turn(n: np.ndarray) -> np.ndarray:
    """``n`` turned by +90 degrees in the horizontal plane (unit; zero when ``n`` is vertical): ``z x n``."""
    t = np.array([-n[1], n[0]]) if len(n) == 2 else np.array([-n[1], n[0], 0.0])
    norm = _norm(t)
    return t / norm if norm > 1e-6 else np.zeros_like(n)


def _unit(v: np.ndarray) -> np.ndarray | None:
    norm = _norm(v)
    return v / norm if norm > 1e-9 else None


@dataclass
class _Walk:
    """The state of one safe-zone walk: what the steps of :func:`plan_sz` read and change. Lengths in metres,
    scaled for a long hop (the module docstring)."""

    ev: Evaluator
    s: SZSettings
    clock: Clock
    goal: np.ndarray
    step: float
    goal_tol: float
    connect: float
    no_progress: float
    max_move: float
    wall_nz: float
    """``|n_z|`` of a normal tilted ``SZSettings.wall_tilt_deg`` from the horizontal."""
    p: np.ndarray
    path: list[np.ndarray]
    best: float
    """The walk's nearest distance to the goal so far."""
    since_best: int = 0
    it: int = 0
    visits: dict[tuple[int, ...], int] = field(default_factory=dict)
    following: bool = False
    """Whether the walk follows an obstacle's boundary (in the sense :attr:`sense`), since :attr:`d_hit`."""
    sense: float = 1.0
    d_hit: float = np.inf
    g_p: np.ndarray | None = None
    """``grad U`` at :attr:`p`, when known."""


_Stop = tuple[PlannerStatus, str]
"""Why a walk ends: its status and a sentence (empty at the goal)."""


def plan_sz(scene: apf.Scene, safe_zone: apf.SafeZone, settings: SZSettings, *, planner: str = "sz",
            build_time_s: float = 0.0) -> PlannerResult:
    """Plan with the safe-zone algorithm; see the module docstring for the problem and the method."""
    s = settings
    ev = Evaluator(safe_zone, scene)
    start, goal = scene.start.astype(float), scene.goal.astype(float)
    hop = float(np.linalg.norm(goal - start))
    scale = max(1.0, hop / (s.steps_per_hop * s.step_m)) if s.steps_per_hop else 1.0
    p = start.copy()
    w = _Walk(ev, s, Clock(s.time_limit_s), goal, step=s.step_m * scale, goal_tol=s.goal_tolerance_m * scale,
              connect=s.connect_radius_m * scale, no_progress=s.no_progress_m * scale,
              max_move=0.3 * scale,      # 0.3 m: push_into_safe_zone's default
              wall_nz=float(np.sin(np.radians(s.wall_tilt_deg))), p=p, path=[p], best=float(np.linalg.norm(goal - p)))
    status, detail = PlannerStatus.ITERATION_LIMIT, f"{s.max_iterations} steps without reaching the goal"
    try:
        while w.it < s.max_iterations:
            w.it += 1
            stop = _advance(w)
            if stop is not None:
                status, detail = stop
                break
        arr = np.array(w.path)
        if status is PlannerStatus.OK:
            arr = repair(ev, np.vstack([arr, goal]), s.max_repair_rounds, s.max_push, w.max_move)
    except FieldError as e:
        status, detail, arr = PlannerStatus.FIELD_ERROR, str(e), np.array(w.path)
    solve = w.clock.elapsed()
    if status is not PlannerStatus.OK:
        log.info("sz on %s: %s (%s)", scene.name, status.value, detail)
    return finish(scene, arr, status, planner=planner, method="sz", effort=Effort(w.it, ev.count, build_time_s, solve),
                  extras={"detail": detail} if detail else {})


def _advance(w: _Walk) -> _Stop | None:
    """One step of the walk: towards the goal while that stays safe, else along the boundary; why it ends, if so."""
    dg = w.goal - w.p
    dist = _norm(dg)
    stop = _ended(w, dist)
    if stop is not None:
        return stop
    e = dg / dist
    h = min(w.step, dist)
    q = _straight(w, e, h, dist) if not w.following or dist < w.d_hit - 1e-3 * w.step else None
    if q is None:                            # slide perpendicular to n, pushed back along -n
        slid = _slide(w, e, h)
        if isinstance(slid, tuple):
            return slid
        q = slid
    w.p = q
    w.path.append(q)
    return _progress(w)


def _ended(w: _Walk, dist: float) -> _Stop | None:
    """At the goal (or in straight reach of it), or out of time."""
    ev, s, clock = w.ev, w.s, w.clock
    if dist <= w.goal_tol or (dist <= w.connect and ev.keeps(w.p[None], w.goal[None])[0]):
        return PlannerStatus.OK, ""
    if clock.over():
        return PlannerStatus.TIME_LIMIT, f"{s.time_limit_s} s spent after {w.it} steps"
    if w.it % _FORECAST_EVERY == 0 and (need := clock.elapsed() / w.it * dist / w.step) > clock.left():
        return PlannerStatus.TIME_LIMIT, (f"the {dist:.1f} m left would take at least {need:.2f} s at "
                                          f"{1000 * clock.elapsed() / w.it:.2f} ms per {w.step:g} m step, beyond "
                                          f"the {s.time_limit_s} s budget")
    return None


def _straight(w: _Walk, e: np.ndarray, h: float, dist: float) -> np.ndarray | None:
    """The step ``h`` towards the goal when it stays in the safe zone; else None, and where the walk meets an
    obstacle it starts following its boundary, in the sense that turns towards the goal."""
    cand = w.ev.clip(w.p + h * e)
    u, g = w.ev.one(cand)
    if u <= w.ev.u_safe:
        w.g_p, w.following = g, False
        return cand
    if not w.following:
        w.g_p = g                          # the normal where the walk met the obstacle
        w.following, w.d_hit = True, dist
        unit = _unit(g)
        n = unit if unit is not None else -e
        t_goal = e - float(e @ n) * n
        w.sense = -1.0 if float(t_goal @ _turn(n)) < -1e-9 else 1.0
    return None


def _slide(w: _Walk, e: np.ndarray, h: float) -> np.ndarray | _Stop:
    """The step ``h`` perpendicular to the normal, pushed back into the safe zone; a stop when that fails."""
    n = _unit(w.g_p) if w.g_p is not None else None
    if n is None:
        w.following = False
        n = -e
    t = _slide_direction(w, e, n)
    q, safe, _, w.g_p = w.ev.push_into_safe_zone(w.ev.clip(w.p + h * t + 0.5 * h * n), w.s.max_push, w.max_move)
    if not safe:
        return PlannerStatus.STUCK, f"could not return to the safe zone at {q.round(3).tolist()}"
    return q


def _slide_direction(w: _Walk, e: np.ndarray, n: np.ndarray) -> np.ndarray:
    """The unit direction of a slide along the surface of normal ``n``: the boundary turn on a wall while following
    it, else the goal direction projected on the tangent plane (the turn when that vanishes)."""
    t_goal = e - float(e @ n) * n
    turn = _turn(n)
    wall = len(n) == 2 or abs(float(n[2])) <= w.wall_nz
    if w.s.follow_boundary and w.following and wall and float(turn @ turn) > 0:
        base = w.sense * turn
        t = base + (t_goal - float(t_goal @ turn) * turn)
        t = t_goal if float(t_goal @ base) > 1e-9 else t
    else:
        t = t_goal if _norm(t_goal) > 0.2 else (w.sense * turn if float(turn @ turn) > 0 else t_goal)
    unit = _unit(t)
    if unit is None:
        unit = _unit(w.sense * _turn(n)) if float(_turn(n) @ _turn(n)) > 0 else _unit(np.cross(n, [1, 0, 0]))
    assert unit is not None     # a turn of a unit normal, or its cross product with x: never zero together
    return unit


def _progress(w: _Walk) -> _Stop | None:
    """After a step: stuck when no nearer to the goal for the detour allowed, oscillating when a place is entered
    too often."""
    d_new = _norm(w.goal - w.p)
    if d_new < w.best - 1e-3 * w.step:
        w.best, w.since_best = d_new, 0
    else:
        w.since_best += 1
        if w.since_best * w.step >= w.no_progress:
            return PlannerStatus.STUCK, (f"no progress towards the goal for {w.since_best} steps, {w.best:.3f} m "
                                         "from it")
    cell = tuple(np.floor(w.p / (0.5 * w.step)).astype(int))
    w.visits[cell] = w.visits.get(cell, 0) + 1
    if w.visits[cell] >= w.s.revisit_limit:
        return PlannerStatus.OSCILLATING, (f"entered the same place {w.visits[cell]} times near "
                                           f"{w.p.round(3).tolist()}, {w.best:.3f} m from the goal")
    return None


PLANNER = Planner(SZSettings, plan_sz)
"""The safe-zone walk (a line of :data:`optplan.planners.registry.METHODS`)."""
