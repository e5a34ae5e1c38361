"""The paper's algorithm of moving independent points (its figures 4-7).

Problem: find an ordered polyline from start to goal whose points lie in the safe zone ``U(p) <= u_safe`` of the
grown boxes and whose segments keep the clearance by exact geometry.

Method (the paper's): ``N`` points are placed evenly on the segment start -> goal. Every point but the first and
last moves a step ``h`` along the normalised negative gradient ``-grad U / |grad U|`` until its field value is in
the safe zone; all points move at once, evaluated in one batched CasADi call per iteration. Where the gradient is
below a floor (inside a box, on a plateau, on a line of symmetry), or after a point has reversed its direction
repeatedly, the paper's ring of candidates decides: the point goes to the candidate of least field value on a
circle (2-D) or a sampled sphere (3-D) around it.

Additions: each move tries the step lengths ``h, 2h, 4h, ...`` at once (one batched call) and takes the shortest
that reaches the safe zone (``MIPSettings.line_search_steps``). Moved points stay a margin (default the clearance)
inside the workspace bounds, since boxes standing on the floor have a lower field there, which otherwise draws
points down onto it; a direction that would leave those bounds loses that component (projected gradient). By
default (``MIPSettings.normal_moves``) a point also loses the component along the path (the chord of its two
neighbours), so that points spread sideways instead of bunching along a line of symmetry. When every point is
safe, segments that cut in (exact geometry) get their midpoint inserted as a new moving point, for a bounded
number of rounds; the path is then shortened by greedy exact-geometry shortcuts between its points
(``MIPSettings.shortcut``: the moved points zigzag, since each moves on its own). A point whose field value stops
decreasing marks the run as stuck; caps on iterations, rounds, points and time make every run end.
"""

from __future__ import annotations

import logging

import numpy as np

import apf
from optplan.planners._core import Clock, Evaluator, FieldError, finish, shortcut
from optplan.planners.result import PlannerResult, PlannerStatus
from optplan.planners.settings import MIPSettings

__all__ = ["plan_mip", "ring"]

log = logging.getLogger(__name__)


def ring(dimension: int, count: int) -> np.ndarray:
    """Unit directions of the ring of candidates: ``count`` on a circle in 2-D, ``2 count`` on a Fibonacci sphere
    in 3-D; shape ``(K, d)``."""
    if dimension == 2:
        a = 2 * np.pi * np.arange(count) / count
        return np.column_stack([np.cos(a), np.sin(a)])
    k = 2 * count
    i = np.arange(k) + 0.5
    z = 1 - 2 * i / k
    r = np.sqrt(1 - z * z)
    a = np.pi * (1 + 5 ** 0.5) * i
    return np.column_stack([r * np.cos(a), r * np.sin(a), z])


def plan_mip(scene: apf.Scene, safe_zone: apf.SafeZone, settings: MIPSettings, *, planner: str = "mip",
             build_time_s: float = 0.0) -> PlannerResult:
    """Plan with the moving-independent-points algorithm; see the module docstring."""
    s = settings
    ev = Evaluator(safe_zone, scene)
    clock = Clock(s.time_limit_s)
    c = scene.clearance
    directions = ring(scene.dimension, s.ring_points)
    steps = s.step_m * 2.0 ** np.arange(max(1, s.line_search_steps))
    margin = c if s.bounds_margin_m is None else float(s.bounds_margin_m)
    half = 0.5 * (ev.bmax - ev.bmin)
    bmin, bmax = ev.bmin + np.minimum(margin, half), ev.bmax - np.minimum(margin, half)

    def clip(X: np.ndarray) -> np.ndarray:
        return np.clip(X, bmin, bmax)
    P = np.linspace(scene.start.astype(float), scene.goal.astype(float), s.n_points)
    status, detail = PlannerStatus.ITERATION_LIMIT, f"{s.max_iterations} iterations without a safe path"
    it, rounds = 0, 0
    extras: dict = {}

    def fresh(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return np.full(m, np.inf), np.zeros(m, dtype=int), np.zeros((m, scene.dimension)), np.zeros(m, dtype=int)

    best_u, since, prev_dir, reversals = fresh(len(P) - 2)
    try:
        while it < s.max_iterations:
            if clock.over():
                status, detail = PlannerStatus.TIME_LIMIT, f"{s.time_limit_s} s spent after {it} iterations"
                break
            it += 1
            inner = P[1:-1]
            u, g = ev.batch(inner) if len(inner) else (np.zeros(0), np.zeros((0, scene.dimension)))
            unsafe = u > ev.u_safe
            if not unsafe.any():
                bad = np.flatnonzero(~ev.keeps(P[:-1], P[1:]))
                if bad.size == 0:
                    status, detail = PlannerStatus.OK, ""
                    if s.shortcut:
                        extras["points_length_m"] = apf.path_length(P)
                        extras["points"] = len(P)
                        P = shortcut(ev, P)
                    break
                if rounds >= s.max_insert_rounds or len(P) + bad.size > s.max_points:
                    status = PlannerStatus.CLEARANCE
                    detail = f"{bad.size} segments still cut the clearance after {rounds} rounds of inserted points"
                    break
                rounds += 1
                P = np.insert(P, bad + 1, 0.5 * (P[bad] + P[bad + 1]), axis=0)
                best_u, since, prev_dir, reversals = fresh(len(P) - 2)
                continue
            idx = np.flatnonzero(unsafe)
            gn = np.linalg.norm(g[idx], axis=1)
            d = -g[idx] / np.maximum(gn, 1e-300)[:, None]
            x = inner[idx]
            if s.normal_moves:                       # move normal to the path: the chord of the neighbours
                tau = P[2 + idx] - P[idx]
                tau = tau / np.maximum(np.linalg.norm(tau, axis=1), 1e-300)[:, None]
                d = d - np.sum(d * tau, axis=1)[:, None] * tau
            out = ((x <= bmin) & (d < 0)) | ((x >= bmax) & (d > 0))
            d = np.where(out, 0.0, d)
            dn = np.linalg.norm(d, axis=1)
            use_ring = (gn < s.gradient_floor) | (dn < 1e-6) | (reversals[idx] >= s.reversal_limit)
            d = d / np.maximum(dn, 1e-300)[:, None]
            step = np.full(len(idx), s.step_m)
            lines = np.flatnonzero(~use_ring)
            if len(steps) > 1 and lines.size:         # "move until safe": steps h, 2h, 4h, ... tried at once
                trial = clip(x[lines][:, None, :] + steps[None, :, None] * d[lines][:, None, :])
                tu = ev.values(trial.reshape(-1, scene.dimension)).reshape(lines.size, -1)
                safe = tu <= ev.u_safe
                pick = np.where(safe.any(axis=1), np.argmax(safe, axis=1), np.argmin(tu, axis=1))
                lower = tu[np.arange(lines.size), pick] < u[idx[lines]]
                step[lines] = np.where(lower, steps[pick], s.step_m)
            if use_ring.any():
                r_idx = np.flatnonzero(use_ring)
                cand = clip(x[r_idx][:, None, :] + s.ring_radius_m * directions[None])   # (R, K, d)
                vals = ev.values(cand.reshape(-1, scene.dimension)).reshape(len(r_idx), -1)
                if s.normal_moves:
                    along = np.abs(np.einsum("kd,rd->rk", directions, tau[r_idx])) > 0.5
                    vals = np.where(along, np.inf, vals)
                # least value; near-ties go to the lowest ring index, the same for all points (consistent sides)
                low = vals <= vals.min(axis=1, keepdims=True) * (1 + 1e-6) + 1e-15
                pick = cand[np.arange(len(r_idx)), np.argmax(low, axis=1)]
                delta = pick - x[r_idx]
                dl = np.linalg.norm(delta, axis=1)
                d[r_idx] = delta / np.maximum(dl, 1e-300)[:, None]
                step[r_idx] = dl
                reversals[idx[r_idx]] = 0
            flips = np.sum(d * prev_dir[idx], axis=1) < -0.5
            reversals[idx] += flips
            prev_dir[idx] = d
            P[1 + idx] = clip(x + step[:, None] * d)
            improved = u[idx] < best_u[idx] - 1e-12
            best_u[idx] = np.where(improved, u[idx], best_u[idx])
            since[idx] = np.where(improved, 0, since[idx] + 1)
            if since.max(initial=0) >= s.no_progress_iterations:
                k = int(np.argmax(since))
                status = PlannerStatus.STUCK
                detail = f"point {k + 1} at {P[k + 1].round(3).tolist()} has not lowered its field value for " \
                         f"{since[k]} moves"
                break
    except FieldError as e:
        status, detail = PlannerStatus.FIELD_ERROR, str(e)
    solve = clock.elapsed()
    if status is not PlannerStatus.OK:
        log.info("mip on %s: %s (%s)", scene.name, status.value, detail)
    if detail:
        extras["detail"] = detail
    return finish(scene, P, status, planner=planner, method="mip", iterations=it, evaluations=ev.count,
                  build_time_s=build_time_s, solve_time_s=solve, extras=extras)
