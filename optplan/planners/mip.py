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
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import apf
from apf.errors import FieldError
from optplan.planners._core import Clock, Effort, Evaluator, finish, shortcut
from optplan.planners.registry import Planner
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


@dataclass
class _Points:
    """The state of one moving-points run: what the steps of :func:`plan_mip` read and change."""

    ev: Evaluator
    s: MIPSettings
    dimension: int
    bmin: np.ndarray
    bmax: np.ndarray
    """The bounds the points move in (the flight bounds less the margin)."""
    directions: np.ndarray
    """The ring's unit directions (:func:`ring`)."""
    steps: np.ndarray
    """The line search's steps ``h, 2h, 4h, ...``, m."""
    P: np.ndarray
    rounds: int = 0
    extras: dict[str, Any] = field(default_factory=dict)
    best_u: np.ndarray = field(init=False)
    since: np.ndarray = field(init=False)
    prev_dir: np.ndarray = field(init=False)
    reversals: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.fresh()

    def fresh(self) -> None:
        """Each inner point's best field value, moves since it improved, last direction and reversals, reset."""
        m = len(self.P) - 2
        self.best_u, self.since = np.full(m, np.inf), np.zeros(m, dtype=int)
        self.prev_dir, self.reversals = np.zeros((m, self.dimension)), np.zeros(m, dtype=int)

    def clip(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(np.clip(X, self.bmin, self.bmax))


_Stop = tuple[PlannerStatus, str]
"""Why a run ends: its status and a sentence (empty for a safe path)."""


def plan_mip(scene: apf.Scene, safe_zone: apf.SafeZone, settings: MIPSettings, *, planner: str = "mip",
             build_time_s: float = 0.0) -> PlannerResult:
    """Plan with the moving-independent-points algorithm; see the module docstring."""
    s = settings
    ev = Evaluator(safe_zone, scene)
    clock = Clock(s.time_limit_s)
    margin = scene.clearance if s.bounds_margin_m is None else float(s.bounds_margin_m)
    half = 0.5 * (ev.bmax - ev.bmin)
    m = _Points(ev, s, scene.dimension, ev.bmin + np.minimum(margin, half), ev.bmax - np.minimum(margin, half),
                ring(scene.dimension, s.ring_points), s.step_m * 2.0 ** np.arange(max(1, s.line_search_steps)),
                np.linspace(scene.start.astype(float), scene.goal.astype(float), s.n_points))
    status, detail = PlannerStatus.ITERATION_LIMIT, f"{s.max_iterations} iterations without a safe path"
    it = 0
    try:
        while it < s.max_iterations:
            if clock.over():
                status, detail = PlannerStatus.TIME_LIMIT, f"{s.time_limit_s} s spent after {it} iterations"
                break
            it += 1
            stop = _iterate(m)
            if stop is not None:
                status, detail = stop
                break
    except FieldError as e:
        status, detail = PlannerStatus.FIELD_ERROR, str(e)
    solve = clock.elapsed()
    if status is not PlannerStatus.OK:
        log.info("mip on %s: %s (%s)", scene.name, status.value, detail)
    if detail:
        m.extras["detail"] = detail
    return finish(scene, m.P, status, planner=planner, method="mip", effort=Effort(it, ev.count, build_time_s, solve),
                  extras=m.extras)


def _iterate(m: _Points) -> _Stop | None:
    """One iteration: every unsafe inner point moves; when none is unsafe, the segments are judged."""
    inner = m.P[1:-1]
    u, g = m.ev.batch(inner) if len(inner) else (np.zeros(0), np.zeros((0, m.dimension)))
    unsafe = u > m.ev.u_safe
    if not unsafe.any():
        return _all_safe(m)
    idx = np.flatnonzero(unsafe)
    _move(m, idx, u, g)
    if m.since.max(initial=0) >= m.s.no_progress_iterations:
        k = int(np.argmax(m.since))
        return PlannerStatus.STUCK, (f"point {k + 1} at {m.P[k + 1].round(3).tolist()} has not lowered its field "
                                     f"value for {m.since[k]} moves")
    return None


def _all_safe(m: _Points) -> _Stop | None:
    """Every point is safe: done when every segment keeps the clearance (then shortcut), else a point into the
    middle of each segment that does not (a new round)."""
    s, P = m.s, m.P
    bad = np.flatnonzero(~m.ev.keeps(P[:-1], P[1:]))
    if bad.size == 0:
        if s.shortcut:
            m.extras["points_length_m"] = apf.path_length(P)
            m.extras["points"] = len(P)
            m.P = shortcut(m.ev, P)
        return PlannerStatus.OK, ""
    if m.rounds >= s.max_insert_rounds or len(P) + bad.size > s.max_points:
        return PlannerStatus.CLEARANCE, f"{bad.size} segments still cut the clearance after {m.rounds} rounds of " \
                                        "inserted points"
    m.rounds += 1
    m.P = np.insert(P, bad + 1, 0.5 * (P[bad] + P[bad + 1]), axis=0)
    m.fresh()
    return None


def _move(m: _Points, idx: np.ndarray, u: np.ndarray, g: np.ndarray) -> None:
    """Move the unsafe inner points ``idx`` down the gradient (normal to the path with ``normal_moves``), by the
    line search's first safe step, or to the ring's lowest candidate where the gradient is flat, blocked by the
    bounds or keeps reversing."""
    s, P = m.s, m.P
    x = P[1:-1][idx]
    gn = np.linalg.norm(g[idx], axis=1)
    d = -g[idx] / np.maximum(gn, 1e-300)[:, None]
    tau = None
    if s.normal_moves:                       # move normal to the path: the chord of the neighbours
        tau = P[2 + idx] - P[idx]
        tau = tau / np.maximum(np.linalg.norm(tau, axis=1), 1e-300)[:, None]
        d = d - np.sum(d * tau, axis=1)[:, None] * tau
    out = ((x <= m.bmin) & (d < 0)) | ((x >= m.bmax) & (d > 0))
    d = np.where(out, 0.0, d)
    dn = np.linalg.norm(d, axis=1)
    use_ring = (gn < s.gradient_floor) | (dn < 1e-6) | (m.reversals[idx] >= s.reversal_limit)
    d = d / np.maximum(dn, 1e-300)[:, None]
    step = np.full(len(idx), s.step_m)
    lines = np.flatnonzero(~use_ring)
    if len(m.steps) > 1 and lines.size:
        step[lines] = _line_steps(m, x[lines], d[lines], u[idx[lines]])
    if use_ring.any():
        r_idx = np.flatnonzero(use_ring)
        d[r_idx], step[r_idx] = _ring_moves(m, x[r_idx], None if tau is None else tau[r_idx])
        m.reversals[idx[r_idx]] = 0
    flips = np.sum(d * m.prev_dir[idx], axis=1) < -0.5
    m.reversals[idx] += flips
    m.prev_dir[idx] = d
    P[1 + idx] = m.clip(x + step[:, None] * d)
    improved = u[idx] < m.best_u[idx] - 1e-12
    m.best_u[idx] = np.where(improved, u[idx], m.best_u[idx])
    m.since[idx] = np.where(improved, 0, m.since[idx] + 1)


def _line_steps(m: _Points, x: np.ndarray, d: np.ndarray, u: np.ndarray) -> np.ndarray:
    """"Move until safe": the steps ``h, 2h, 4h, ...`` along ``d`` tried at once; per point the first safe one, else
    the lowest, when it lowers the field value ``u`` (else ``h``)."""
    trial = m.clip(x[:, None, :] + m.steps[None, :, None] * d[:, None, :])
    tu = m.ev.values(trial.reshape(-1, m.dimension)).reshape(len(x), -1)
    safe = tu <= m.ev.u_safe
    pick = np.where(safe.any(axis=1), np.argmax(safe, axis=1), np.argmin(tu, axis=1))
    lower = tu[np.arange(len(x)), pick] < u
    return np.where(lower, m.steps[pick], m.s.step_m)


def _ring_moves(m: _Points, x: np.ndarray, tau: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Per point the ring candidate of least field value (not along the path ``tau`` with ``normal_moves``): unit
    directions and step lengths."""
    cand = m.clip(x[:, None, :] + m.s.ring_radius_m * m.directions[None])   # (R, K, d)
    vals = m.ev.values(cand.reshape(-1, m.dimension)).reshape(len(x), -1)
    if tau is not None:
        along = np.abs(np.einsum("kd,rd->rk", m.directions, tau)) > 0.5
        vals = np.where(along, np.inf, vals)
    # least value; near-ties go to the lowest ring index, the same for all points (consistent sides)
    low = vals <= vals.min(axis=1, keepdims=True) * (1 + 1e-6) + 1e-15
    pick = cand[np.arange(len(x)), np.argmax(low, axis=1)]
    delta = pick - x
    dl = np.linalg.norm(delta, axis=1)
    return delta / np.maximum(dl, 1e-300)[:, None], dl


PLANNER = Planner(MIPSettings, plan_mip)
"""The moving independent points (a line of :data:`optplan.planners.registry.METHODS`)."""
