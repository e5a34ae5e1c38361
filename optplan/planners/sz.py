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

import numpy as np

import apf
from optplan.planners._core import Clock, Evaluator, FieldError, finish, repair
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


def plan_sz(scene: apf.Scene, safe_zone: apf.SafeZone, settings: SZSettings, *, planner: str = "sz",
            build_time_s: float = 0.0) -> PlannerResult:
    """Plan with the safe-zone algorithm; see the module docstring for the problem and the method."""
    s = settings
    ev = Evaluator(safe_zone, scene)
    clock = Clock(s.time_limit_s)
    start, goal = scene.start.astype(float), scene.goal.astype(float)
    hop = float(np.linalg.norm(goal - start))
    scale = max(1.0, hop / (s.steps_per_hop * s.step_m)) if s.steps_per_hop else 1.0
    step, goal_tol, connect = s.step_m * scale, s.goal_tolerance_m * scale, s.connect_radius_m * scale
    no_progress, max_move = s.no_progress_m * scale, 0.3 * scale      # 0.3 m: push_into_safe_zone's default
    wall_nz = float(np.sin(np.radians(s.wall_tilt_deg)))     # |n_z| of a normal tilted that much
    p = start.copy()
    path = [p]
    best = float(np.linalg.norm(goal - p))
    since_best, it = 0, 0
    visits: dict[tuple[int, ...], int] = {}
    following, sense, d_hit = False, 1.0, np.inf
    g_p = None                                   # grad U at p, when known
    status, detail = PlannerStatus.ITERATION_LIMIT, f"{s.max_iterations} steps without reaching the goal"
    try:
        while it < s.max_iterations:
            it += 1
            dg = goal - p
            dist = _norm(dg)
            if dist <= goal_tol or (dist <= connect and ev.keeps(p[None], goal[None])[0]):
                status, detail = PlannerStatus.OK, ""
                break
            if clock.over():
                status, detail = PlannerStatus.TIME_LIMIT, f"{s.time_limit_s} s spent after {it} steps"
                break
            if it % _FORECAST_EVERY == 0 and (need := clock.elapsed() / it * dist / step) > clock.left():
                status = PlannerStatus.TIME_LIMIT
                detail = (f"the {dist:.1f} m left would take at least {need:.2f} s at "
                          f"{1000 * clock.elapsed() / it:.2f} ms per {step:g} m step, beyond the {s.time_limit_s} s "
                          f"budget")
                break
            e = dg / dist
            h = min(step, dist)
            q = None
            if not following or dist < d_hit - 1e-3 * step:
                cand = ev.clip(p + h * e)
                u, g = ev.one(cand)
                if u <= ev.u_safe:
                    q, g_p, following = cand, g, False
                elif not following:
                    g_p = g                          # the normal where the walk met the obstacle
                    following, d_hit = True, dist
                    n = _unit(g) if _unit(g) is not None else -e
                    t_goal = e - float(e @ n) * n
                    sense = -1.0 if float(t_goal @ _turn(n)) < -1e-9 else 1.0
            if q is None:                            # slide perpendicular to n, pushed back along -n
                n = _unit(g_p) if g_p is not None else None
                if n is None:
                    following = False
                    n = -e
                t_goal = e - float(e @ n) * n
                turn = _turn(n)
                wall = len(n) == 2 or abs(float(n[2])) <= wall_nz
                if s.follow_boundary and following and wall and float(turn @ turn) > 0:
                    base = sense * turn
                    t = base + (t_goal - float(t_goal @ turn) * turn)
                    t = t_goal if float(t_goal @ base) > 1e-9 else t
                else:
                    t = t_goal if _norm(t_goal) > 0.2 else (sense * turn if float(turn @ turn) > 0 else t_goal)
                t = _unit(t)
                if t is None:
                    t = _unit(sense * _turn(n)) if float(_turn(n) @ _turn(n)) > 0 else _unit(np.cross(n, [1, 0, 0]))
                q, safe, _, g_p = ev.push_into_safe_zone(ev.clip(p + h * t + 0.5 * h * n), s.max_push, max_move)
                if not safe:
                    status, detail = PlannerStatus.STUCK, f"could not return to the safe zone at {q.round(3).tolist()}"
                    break
            p = q
            path.append(p)
            d_new = _norm(goal - p)
            if d_new < best - 1e-3 * step:
                best, since_best = d_new, 0
            else:
                since_best += 1
                if since_best * step >= no_progress:
                    status = PlannerStatus.STUCK
                    detail = f"no progress towards the goal for {since_best} steps, {best:.3f} m from it"
                    break
            cell = tuple(np.floor(p / (0.5 * step)).astype(int))
            visits[cell] = visits.get(cell, 0) + 1
            if visits[cell] >= s.revisit_limit:
                status = PlannerStatus.OSCILLATING
                detail = f"entered the same place {visits[cell]} times near {p.round(3).tolist()}, {best:.3f} m " \
                         f"from the goal"
                break
        arr = np.array(path)
        if status is PlannerStatus.OK:
            arr = repair(ev, np.vstack([arr, goal]), s.max_repair_rounds, s.max_push, max_move)
    except FieldError as e:
        status, detail, arr = PlannerStatus.FIELD_ERROR, str(e), np.array(path)
    solve = clock.elapsed()
    if status is not PlannerStatus.OK:
        log.info("sz on %s: %s (%s)", scene.name, status.value, detail)
    return finish(scene, arr, status, planner=planner, method="sz", iterations=it, evaluations=ev.count,
                  build_time_s=build_time_s, solve_time_s=solve, extras={"detail": detail} if detail else {})
