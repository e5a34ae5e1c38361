"""The smoothing stage: from a planner's polyline to a smooth, short path that keeps the clearance.

The method (the program itself is in :mod:`optplan.smoother.problem`):

1. set aside the vertical take-off and landing legs of a low start or goal (:meth:`apf.Scene.leg_indices`: the
   path ``[start, takeoff_point, ..., landing_point, goal]``); they are kept as they are, and what lies between
   them is smoothed inside the flight bounds (``ground_clearance`` above the floor);
2. resample that part by arc length to N points (the warm start, and the endpoints' parameters);
3. solve the program with the chosen NLP method, its length at most the length of the part handed over (the
   smoother may not make the path longer);
4. judge the result, legs included, by the one judge (:func:`apf.judge_path`: exact geometry, segments included);
   where the clearance is lost between samples, solve again with twice as many field samples per segment (plus
   one), warm-started from the last solution, up to ``max_densify`` times;
5. return the smoothed path only when it passes the judge and is no longer than the input; otherwise the
   planner's path unchanged, with a status that says why. Solver exceptions never escape: they become a status.

Among many boxes (more than :data:`LOCAL_BOXES`) the field of every box at every sample would cost seconds an
iteration: there each evaluation point carries as parameters only the boxes whose term can matter within
:data:`LOCAL_REACH_M` of where the round starts it (:meth:`Smoother._local_boxes`), the program bounds the points
to that reach, and the field's upper bound at each point is lowered by what every other box can add there
(:func:`apf.obstacles.box.far_bound`, at most :data:`FAR_SHARE` of ``u_safe``), so ``U <= u_safe`` still holds
for the whole field wherever the constraint does. A solution at the edge of its reach starts another round from
there (at most :data:`MAX_RECENTRED`). The program depends only on N, the samples and the slot count, so it is
built once for any path among any boxes.

A planner's path shortened in the exact free space is taut: where it wraps an obstacle at the clearance, any
smoother path near it is longer, so there the cap keeps (nearly) the planner's path.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, NamedTuple

import casadi as ca
import numpy as np
from scipy.spatial import cKDTree

import apf
import apf.judge
from apf.obstacles.box import Box, box_slots, corners, far_bound, slot_values
from optplan.errors import InputError
from optplan.smoother.measures import bending_energy, path_length, resample
from optplan.smoother.problem import SmoothingProblem, build_problem
from optplan.smoother.result import SmootherResult, SmootherStatus
from optplan.smoother.settings import SmootherSettings
from optplan.smoother.solvers import EXPERIMENTAL, SOLVERS, available_solvers

__all__ = ["CACHE_SIZE", "LOCAL_BOXES", "Smoother", "clear_cache", "smooth_path"]

log = logging.getLogger(__name__)

_HEADROOM = 1.05        # a relaxed field bound sits this factor above the initial path's field: a strict start

CACHE_SIZE = 8
"""Number of distinct programs (safe zone x settings) the module keeps built for reuse."""

LOCAL_BOXES = 64
"""Above this many boxes each evaluation point of the program carries only the boxes near it, as parameters (the
field of the others bounded and taken off its bound, the points kept within the reach the bound holds for)."""
LOCAL_REACH_M = 1.0
"""How far a point may move in a round, in each coordinate, metres, with boxes as parameters (a solution that
reaches it starts another round from there)."""
FAR_SHARE = 1e-4
"""What all the boxes left out of a point may add to the field, at most, as a share of ``u_safe``."""
MAX_RECENTRED = 4
"""Rounds started again from a solution that reached its reach."""


class _LocalBoxes(NamedTuple):
    """The boxes of one round's evaluation points (:meth:`Smoother._local_boxes`)."""

    slots: int
    slots_matrix: np.ndarray
    """``(3 d + 2, slots M)``: each evaluation point's boxes (:func:`apf.obstacles.box.box_slots`)."""
    far: np.ndarray
    """``(M,)``: the bound of what the other boxes add at each point within the reach."""
    reach: float
    lbx: np.ndarray
    ubx: np.ndarray
    """The reach about the round's start, per coordinate of the interior points."""

_clock = time.perf_counter
"""The clock of the time cap (``SmootherSettings.max_time_s``), s; tests replace it."""

_STOPPED = ("User_Requested_Stop", "Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")
"""Return statuses of a solve stopped by the time cap (the iteration callback, IPOPT's own wall-time limit)."""


class _Deadline(ca.Callback):
    """nlpsol's iteration callback: asks the solver to stop (``User_Requested_Stop``) at its first iteration after
    :attr:`at` on :data:`_clock`. One per built solver, set before each solve under the program's lock."""

    def __init__(self, nlp: dict[str, ca.MX]):
        ca.Callback.__init__(self)
        self._sizes = {"x": nlp["x"].numel(), "lam_x": nlp["x"].numel(), "g": nlp["g"].numel(),
                       "lam_g": nlp["g"].numel(), "f": 1, "lam_p": nlp["p"].numel()}
        self.at = float("inf")
        self.construct("smoother_deadline", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._sizes.get(ca.nlpsol_out(i), 0), 1)

    def eval(self, arg: Sequence[ca.DM]) -> list[int]:
        return [1 if _clock() >= self.at else 0]


_Key = tuple[int, tuple[object, ...], float, SmootherSettings]
"""What a built program depends on (:func:`_program_key`)."""


class _Program(NamedTuple):
    """A built program: the problem, its solver, and the lock its solves hold (the solver is shared by every
    Smoother of the same program, and a CasADi solver's work memory and stats are not safe across threads; solves
    of different programs run in parallel, IPOPT itself guarding its MUMPS calls)."""

    problem: SmoothingProblem
    solver: ca.Function
    lock: threading.Lock
    deadline: _Deadline | None
    """The time cap's iteration callback (None for a plugin that calls none: FATROP)."""


_CACHE: OrderedDict[_Key, dict[tuple[int, int], _Program]] = OrderedDict()
_CACHE_LOCK = threading.Lock()


def _program_key(safe_zone: apf.SafeZone, settings: SmootherSettings, local: bool) -> _Key:
    """What the built programs depend on: the grown obstacles and their field (``local``: the obstacles other
    than the boxes, which are parameters), ``u_safe`` and the settings (an obstacle that cannot be compared by
    value, like a terrain, by identity)."""
    field = safe_zone.field
    built_in = [o for o in field.obstacles if not (local and isinstance(o, Box))]
    return field.dimension, tuple(map(_Same.key, built_in)), float(safe_zone.u_safe), settings


class _Same:
    """An obstacle in a cache key: by value where it hashes, else by identity (kept alive, so never reused)."""

    def __init__(self, obj: object):
        self.obj = obj

    @staticmethod
    def key(obj: object) -> object:
        try:
            hash(obj)
            return obj
        except TypeError:
            return _Same(obj)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Same) and other.obj is self.obj

    def __hash__(self) -> int:
        return id(self.obj)


def _programs(safe_zone: apf.SafeZone, settings: SmootherSettings, local: bool) -> dict[tuple[int, int], _Program]:
    """The cache entry ((samples per segment, box slots) -> program and solver) of this program, most recently
    used."""
    key = _program_key(safe_zone, settings, local)
    with _CACHE_LOCK:
        entry = _CACHE.pop(key, None)
        if entry is None:
            entry = {}
        _CACHE[key] = entry
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return entry


def clear_cache() -> None:
    """Forget every built program (the next smoother of any scene builds afresh)."""
    with _CACHE_LOCK:
        _CACHE.clear()


class _Next(StrEnum):
    """What a round of :meth:`Smoother.solve` leads to."""

    DONE = "done"
    STRICT = "strict bounds"
    """The clearance was lost with relaxed field bounds: the strict program at the same samples."""
    DENSER = "denser samples"
    """The clearance was lost between samples: twice as many, plus one, from this solution."""
    RELAXED_DENSER = "relaxed bounds, denser samples"
    """The strict program failed: relaxed bounds again, denser, from the relaxed solution."""
    RECENTRED = "the boxes near the solution"
    """A point reached the reach its boxes were chosen for (:data:`LOCAL_BOXES`): again, from the solution."""


@dataclass
class _Rounds:
    """The input and state of the rounds of one :meth:`Smoother.solve` (what its steps read and change)."""

    P0: np.ndarray
    """The middle of the path resampled to ``points`` evenly spaced points."""
    head: np.ndarray
    tail: np.ndarray
    """The vertical take-off and landing legs, kept as they are."""
    L0: float
    h0: float
    """Length and even spacing of :attr:`P0`, m."""
    s_max: float
    """Largest spacing allowed, m."""
    length_in: float
    """The length cap: the input middle's length, m."""
    lbx: np.ndarray
    ubx: np.ndarray
    interior0: np.ndarray
    """The initial interior points (flattened, inside the bounds)."""
    k: int
    x0: np.ndarray
    deadline: float = float("inf")
    """When the time cap ends the rounds, on :data:`_clock`."""
    strict: bool = False
    relaxed: bool = False
    """Whether the last round's field bounds were relaxed anywhere."""
    densified: int = 0
    recentred: int = 0
    field0: dict[int, np.ndarray] = field(default_factory=dict)
    """The field at the initial path's evaluation points, by samples per segment."""
    trust: tuple[np.ndarray, np.ndarray] | None = None
    """The last round's reach about its start (lower, upper bounds of the interior points), with local boxes."""
    x_relaxed: np.ndarray | None = None
    strict_failed: bool = False
    rounds: int = 0
    iterations: int = 0
    solve_time: float = 0.0
    extras: dict[str, Any] = field(default_factory=dict)
    objective: float = float("nan")
    status: SmootherStatus = SmootherStatus.SOLVER_FAILED
    X: np.ndarray | None = None
    attempts: list[str] = field(default_factory=list)
    """One line per round: samples, bounds, outcome and what came next."""

    @property
    def smoothed(self) -> np.ndarray:
        """:attr:`X` of a round that succeeded."""
        assert self.X is not None   # an OK round has its points (_after_solution)
        return self.X

    @classmethod
    def start(cls, scene: apf.Scene, s: SmootherSettings, raw: np.ndarray, legs: tuple[int, int]) -> _Rounds:
        """The first round's state for the path ``raw`` whose take-off and landing legs end at ``legs``."""
        up, down = legs
        middle = raw[up:down + 1]
        N = s.points
        P0 = resample(middle, N)
        L0 = path_length(P0)
        h0 = L0 / (N - 1)
        s_max = s.max_spacing_m if s.max_spacing_m is not None else s.spacing_factor * h0
        lbx, ubx = np.tile(scene.flight_bounds_min, N - 2), np.tile(scene.bounds_max, N - 2)
        x0 = np.clip(P0[1:-1].ravel(), lbx, ubx)
        return cls(P0, raw[:up], raw[down + 1:], L0, h0, max(s_max, 1.001 * h0),    # the even spacing stays feasible
                   path_length(middle), lbx, ubx, x0, s.samples_per_segment, x0, _clock() + s.max_time_s)


class Smoother:
    """A smoothing program for one scene's obstacles, N and solver, built once and solved many times.

    Solves, for the interior points ``X`` of ``P = [start, X, goal]`` (N points, ``D_i = P_{i+1} - P_i``)::

        minimise    w_s sum |D_{i+1} - D_i|^2 / h_0^3 + w_l (N - 1) sum |D_i|^2 / L_0 + w_f h_0 sum U(P_i) / u_safe
        subject to  U <= u_safe at every interior point and at k samples inside every segment (in logarithms),
                    |D_i| <= s_max, b_min <= P_i <= b_max,

    with ``U`` the safe zone's field (the obstacles grown by the clearance; ``U <= u_safe`` implies the metric
    clearance, :mod:`apf.clearance`), ``h_0`` and ``L_0`` the even spacing and length of the initial path. Next
    to the endpoints (``endpoint_segments`` segments) the bound is relaxed to ``max(u_safe, U(endpoint),
    U(initial sample))``, and wherever the initial path itself lies outside the safe zone (passages narrower than
    the conservative safe zone) to ``1.05 U(initial sample)``, so the program is feasible at its start; there the
    exact geometry alone judges. When the relaxed solution loses the clearance, the strict program (``u_safe``
    away from the endpoints) is solved from the initial path; when that one fails, the relaxed one with denser
    samples. The derivatives are CasADi's automatic differentiation of the apf field expression.

    The length ``sum |D_i|`` is at most the input's (:meth:`SmoothingProblem.length_bound`): a constraint of the
    relaxed program, which is feasible at its start (the resampled input is no longer than the input); the strict
    program's safe zone may need a longer path than a taut input's, so there, and wherever the solver's tolerance
    leaves the result a little longer, the result is moved towards the resampled input until its length is the
    input's (:func:`_capped`), and judged.

    Parameters
    ----------
    scene : apf.Scene
        Obstacles, workspace bounds and clearance (its start and goal are not used: they come with each path).
    settings : SmootherSettings, optional
    safe_zone : apf.SafeZone, optional
        Default ``apf.SafeZone.from_scene(scene)``.
    reuse : bool, optional
        Take the programs and solvers from the module's bounded cache (:data:`CACHE_SIZE` entries, least
        recently used dropped first) when a smoother of the same program was built before: same safe zone
        (grown boxes, their field parameters, ``u_safe``) and same settings. Then ``build_time_s`` is 0.
        ``False`` builds afresh and shares nothing.

    Attributes
    ----------
    build_time_s : float
        Seconds this constructor spent building (0 when the first-round program came from the cache).

    Raises
    ------
    InputError
        If the solver is not available here, or the safe zone does not match the scene's dimension.
    """

    def __init__(self, scene: apf.Scene, settings: SmootherSettings | None = None,
                 safe_zone: apf.SafeZone | None = None, *, reuse: bool = True):
        if not isinstance(scene, apf.Scene):
            raise InputError("Smoother", "scene", type(scene).__name__, "expected an apf.Scene")
        self.settings = s = settings if settings is not None else SmootherSettings()
        if not isinstance(s, SmootherSettings):
            raise InputError("Smoother", "settings", type(s).__name__, "expected a SmootherSettings")
        if s.solver not in available_solvers(experimental=True):
            raise InputError("SmootherSettings", "solver", s.solver,
                             f"not available here (choose one of {', '.join(available_solvers())})")
        if s.solver in EXPERIMENTAL:
            log.warning("smoother: %s is experimental: it %s (a smoothing stops at its time cap, %g s)", s.solver,
                        EXPERIMENTAL[s.solver], s.max_time_s)
        self.scene = scene
        self.safe_zone = safe_zone if safe_zone is not None else apf.SafeZone.from_scene(scene)
        if self.safe_zone.field.dimension != scene.dimension:
            raise InputError("Smoother", "safe_zone", self.safe_zone.field.dimension,
                             f"the safe zone is {self.safe_zone.field.dimension}-D, the scene "
                             f"{scene.dimension}-D")
        boxes = tuple(o for o in self.safe_zone.field.obstacles if isinstance(o, Box))
        self._boxes = boxes if len(boxes) > LOCAL_BOXES else ()
        """The boxes each evaluation point takes near it (empty: the field of every obstacle is built in)."""
        self._index: tuple[cKDTree, float, np.ndarray] | None = None
        """The boxes' centres, largest half-diagonal and slot columns (:meth:`_local_boxes`, built on first use)."""
        self._built: dict[tuple[int, int], _Program] = {}
        self._shared = _programs(self.safe_zone, s, bool(self._boxes)) if reuse else {}
        self._pending_build_s = 0.0
        if not self._boxes:
            self._get(s.samples_per_segment)
        self.build_time_s = self._pending_build_s

    # -- building -------------------------------------------------------------------------------------------
    def _get(self, k: int, slots: int = 0) -> _Program:
        """The program and solver with ``k`` field samples per segment and ``slots`` boxes per evaluation point
        (built on first use, then cached here and, when reusing, in the module's bounded cache shared by every
        smoother of the same program)."""
        key = (k, slots)
        if key not in self._built:
            with _CACHE_LOCK:
                shared = self._shared.get(key)
            if shared is None:
                t0 = time.perf_counter()
                shared = self._build(k, slots)
                with _CACHE_LOCK:
                    shared = self._shared.setdefault(key, shared)
                self._pending_build_s += time.perf_counter() - t0
                log.debug("built the smoothing program: N=%d k=%d slots=%d solver=%s in %.3f s", self.settings.points,
                          k, slots, self.settings.solver, time.perf_counter() - t0)
            self._built[key] = shared
        return self._built[key]

    def _build(self, k: int, slots: int) -> _Program:
        s = self.settings
        problem = build_problem(self.safe_zone, s.points, k, (s.weight_smoothness, s.weight_length, s.weight_field),
                                slots)
        method = SOLVERS[s.solver]
        opts = {**method.options(s.max_iter, s.tolerance, s.max_time_s), "expand": s.expand}
        deadline = _Deadline(problem.nlp) if method.calls_back else None
        if deadline is not None:
            opts["iteration_callback"] = deadline
        if method.cost_hessian:
            opts["hess_lag"] = _cost_hessian(problem)
        elif not s.expand and method.hess_lag:
            opts["hess_lag"] = problem.hess_lag(upper=method.hessian_upper)
        if problem.jacobian is not None and method.jac_g:   # boxes as parameters: by structure, 10x cheaper
            opts["jac_g"] = problem.jacobian
        solver = None
        if s.jit:
            try:
                solver = ca.nlpsol("smoother", method.plugin, problem.nlp,
                                   {**opts, "jit": True, "compiler": "shell",
                                    "jit_options": {"flags": ["-O2"], "verbose": False}})
            except RuntimeError as e:
                log.warning("JIT compilation of the smoother failed (%s): using the plain program", e)
        if solver is None:
            solver = ca.nlpsol("smoother", method.plugin, problem.nlp, opts)
        return _Program(problem, solver, threading.Lock(), deadline)

    @property
    def problem(self) -> SmoothingProblem:
        """The first-round program (for inspection; with boxes as parameters, one with a box slot each)."""
        return self._get(self.settings.samples_per_segment, 1 if self._boxes else 0).problem

    # -- solving --------------------------------------------------------------------------------------------
    def _check_path(self, path: np.ndarray) -> np.ndarray:
        d = self.scene.dimension
        try:
            P = np.asarray(path, dtype=float)
        except (TypeError, ValueError) as e:
            raise InputError("Smoother.solve", "path", type(path).__name__, "expected an (n, d) array") from e
        if P.ndim != 2 or P.shape[1] != d or P.shape[0] < 2:
            raise InputError("Smoother.solve", "path", P.shape, f"expected shape (n >= 2, {d})")
        if not np.all(np.isfinite(P)):
            raise InputError("Smoother.solve", "path", "non-finite", "every coordinate must be finite")
        if path_length(P) <= 0:
            raise InputError("Smoother.solve", "path", P[0].tolist(), "the path has zero length")
        return P

    def _upper_bounds(self, problem: SmoothingProblem, P: np.ndarray, u0: np.ndarray, relax: bool) -> np.ndarray:
        """``log(bound / u_safe)`` per field constraint, from the initial path ``P`` and the field ``u0`` at its
        interior points and segment samples (the evaluation points of the program at ``P``).

        0 (the bound ``u_safe``) where the initial path is in the safe zone; with ``relax``, ``log(_HEADROOM U /
        u_safe)`` where it is not (a planner's path can keep the metric clearance in a passage narrower than the
        conservative safe zone: the program must be feasible at its start). Next to the endpoints (``m =
        endpoint_segments``) always ``max(u_safe, _HEADROOM U, U(start), U(goal))``.
        """
        s, N = self.settings, problem.points
        u_safe = self.safe_zone.u_safe
        n, m, k = N - 2, s.endpoint_segments, problem.samples_per_segment
        level = np.where(relax & (u0 > u_safe), _HEADROOM * u0, u_safe)
        if m:
            idx = np.arange(1, N - 1)                      # interior point i is near an endpoint: i <= m, i >= N-1-m
            seg = np.arange(N - 1)
            near = np.concatenate([(idx <= m) | (idx >= N - 1 - m), np.tile((seg < m) | (seg >= N - 1 - m), k)])
            u_end = float(self._field(np.vstack([P[0], P[-1]])).max())
            level = np.where(near, np.maximum.reduce([level, _HEADROOM * u0, np.full(len(u0), u_end)]), level)
        relaxed = int(np.count_nonzero(u0[:n] > u_safe))
        if relax and relaxed:
            log.debug("smoother: %d of %d initial points outside the safe zone: their bounds relaxed", relaxed, n)
        return np.log(level / u_safe)

    def solve(self, path: np.ndarray) -> SmootherResult:
        """Smooth ``path`` (its first and last points are the start and goal).

        Parameters
        ----------
        path : numpy.ndarray
            ``(n, d)`` polyline, metres, n >= 2.

        Returns
        -------
        SmootherResult
            Never raises on solver trouble: the status says what happened.

        Raises
        ------
        InputError
            If ``path`` is not a finite ``(n >= 2, d)`` array of positive length.
        """
        s, scene = self.settings, self.scene
        raw = self._check_path(path)
        up, down = scene.leg_indices(raw)          # the vertical take-off and landing legs are kept as they are
        if path_length(raw[up:down + 1]) <= 0:     # the start and the goal share a vertical: nothing to smooth
            return SmootherResult(path=raw, status=SmootherStatus.OK, solver=s.solver, iterations=0,
                                  objective=float("nan"), build_time_s=0.0, solve_time_s=0.0,
                                  min_clearance_m=scene.geometry.path_clearance(raw), smoothness_before=0.0,
                                  smoothness_after=0.0, length_before_m=path_length(raw),
                                  length_after_m=path_length(raw), extras={"detail": "a vertical path: kept"})
        r = _Rounds.start(scene, s, raw, (up, down))
        for _ in range(2 * (s.max_densify + 1) + MAX_RECENTRED):    # each round: one solve, then what to do next
            if r.rounds and _clock() >= r.deadline:
                self._out_of_time(r)
                break
            sol, error = self._solve_round(r)
            step = self._after_failure(r, sol, error) if sol is None or not r.extras.get("success", False) \
                else self._after_solution(r, sol)
            outcome = "reached the edge of its boxes' reach" if step is _Next.RECENTRED else r.status.value
            r.attempts.append(f"k={r.extras['samples_per_segment']} {'strict' if r.extras['strict'] else 'relaxed'}"
                              f" bounds: {outcome}" + (f", then {step.value}" if step is not _Next.DONE else ""))
            if step is _Next.DONE:
                break
        return self._result(r, raw)

    def _solve_round(self, r: _Rounds) -> tuple[dict[str, Any] | None, str | None]:
        """One solve of the program with ``r.k`` samples per segment, strict or relaxed field bounds, from ``r.x0``;
        returns the solution (None when the plugin raised) and the error."""
        N = self.settings.points
        r.rounds += 1
        local = self._local_boxes(r) if self._boxes else None
        problem, solver, lock, deadline = self._get(r.k, 0 if local is None else local.slots)
        P0 = r.P0
        u0 = r.field0.get(r.k)
        if u0 is None:                     # the initial path's field: the same in every round with k samples
            u0 = r.field0[r.k] = self._field(_evaluation_points(P0, r.k))
        ub_strict = self._upper_bounds(problem, P0, u0, relax=False)
        ub_field = ub_strict if r.strict else self._upper_bounds(problem, P0, u0, relax=True)
        r.relaxed = bool(np.any(ub_field > ub_strict))
        lbx, ubx, boxes = r.lbx, r.ubx, None
        if local is not None:              # the boxes left out add at most `far` at any point within the reach
            ub_field = np.log(np.exp(ub_field) - local.far / self.safe_zone.u_safe)
            lbx, ubx, boxes = np.maximum(r.lbx, local.lbx), np.minimum(r.ubx, local.ubx), local.slots_matrix
        # the length cap: in the program with relaxed bounds (feasible at the start); a strict round's safe zone
        # may need a longer path than the input's, so there the cap is made after the solve (_capped)
        cap = np.inf if r.strict else problem.length_bound(r.length_in, r.L0)
        ubg = np.concatenate([ub_field, np.full(N - 1, (r.s_max / r.h0) ** 2), [cap]])
        args = dict(x0=r.x0, p=problem.parameters(P0[0], P0[-1], r.h0, r.L0, boxes), lbx=lbx, ubx=ubx,
                    lbg=np.full(problem.n_constraints, -np.inf), ubg=ubg)
        with lock:
            if deadline is not None:
                deadline.at = r.deadline
            t0 = time.perf_counter()
            try:
                sol = solver(**args)
                error = None
            except RuntimeError as e:      # some plugins raise on failure instead of reporting it
                sol, error = None, str(e).strip().splitlines()[-1][:200] if str(e).strip() else repr(e)
            r.solve_time += time.perf_counter() - t0
            r.extras = self._stats(solver)
        r.iterations += int(r.extras.get("iter_count", 0) or 0)
        r.extras.update(rounds=r.rounds, samples_per_segment=r.k, relaxed_bounds=r.relaxed, strict=r.strict)
        if local is not None:
            r.extras.update(box_slots=local.slots, reach_m=local.reach)
        r.trust = None if local is None else (local.lbx, local.ubx)
        return sol, error

    def _field(self, points: np.ndarray) -> np.ndarray:
        """The field at ``points``: exact with every obstacle built in; with boxes as parameters, the near boxes'
        terms exactly plus at most ``FAR_SHARE u_safe`` for all the others (an upper bound within that of the
        field: the bounds it relaxes stay on the safe side of the judge)."""
        if not self._boxes:
            return self.safe_zone.field.values(points)
        i, j, tau = self._candidates(points, 0.0)
        columns = self._box_index()[2]
        near = np.bincount(i, weights=slot_values(points, columns, (i, j)), minlength=len(points))
        return near + tau * (len(self._boxes) - np.bincount(i, minlength=len(points)))

    def _box_index(self) -> tuple[cKDTree, float, np.ndarray]:
        """The boxes' centres (a k-d tree), largest half-diagonal and slot columns, built on first use."""
        if self._index is None:
            boxes = self._boxes
            lo, hi = corners(boxes)
            self._index = (cKDTree((lo + hi) / 2), float(np.linalg.norm(hi - lo, axis=1).max()) / 2,
                           box_slots(boxes, self.scene.dimension, len(boxes)))
        return self._index

    def _candidates(self, Z: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray, float]:
        """The pairs (point ``i``, box ``j``) to bound one by one at the points ``Z`` for a reach (max norm), and
        ``tau = FAR_SHARE u_safe / boxes``: a box whose centre is farther than ``sqrt(d) (reach + cut) + h`` from a
        point (``cut`` the overshoot beyond which every term is below ``tau``, ``h`` the largest half-diagonal)
        overshoots it by more than ``reach + cut`` along some axis, so its term is below ``tau`` within the reach."""
        boxes, d = self._boxes, self.scene.dimension
        tree, half, _ = self._box_index()
        tau = FAR_SHARE * self.safe_zone.u_safe / len(boxes)
        cut = float(np.log(max(b.beta for b in boxes) / tau) / min(b.gamma for b in boxes))
        found = tree.query_ball_point(Z, np.sqrt(d) * (reach + cut) + half)
        i = np.repeat(np.arange(len(Z)), [len(c) for c in found])
        j = np.concatenate([np.asarray(c, dtype=int) for c in found])
        return i, j, tau

    def _local_boxes(self, r: _Rounds) -> _LocalBoxes:
        """The boxes near each evaluation point of the round's start ``r.x0``: those whose field term can exceed
        ``tau`` (:meth:`_candidates`) anywhere within the reach the points may move, and the bound of what the
        others add there (:func:`apf.obstacles.box.far_bound`)."""
        d, N = self.scene.dimension, self.settings.points
        columns = self._box_index()[2]
        Z = _evaluation_points(np.vstack([r.P0[0], r.x0.reshape(N - 2, d), r.P0[-1]]), r.k)
        reach = LOCAL_REACH_M
        i, j, tau = self._candidates(Z, reach)
        bound = far_bound(self._boxes, Z, reach, (i, j))
        near = bound > tau
        far = np.bincount(i, weights=np.where(near, 0.0, bound), minlength=len(Z)) \
            + tau * (len(self._boxes) - np.bincount(i, minlength=len(Z)))
        counts = np.bincount(i[near], minlength=len(Z))
        slots = max(8, 8 * -(-int(counts.max(initial=0)) // 8))          # a few program sizes, reused
        matrix = np.tile(box_slots((), d, slots), (1, len(Z)))
        at = np.flatnonzero(near)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        matrix[:, i[at] * slots + (np.arange(len(at)) - first[i[at]])] = columns[:, j[at]]
        log.debug("smoother: %d to %d of %d boxes near each point (reach %.2f m, %d slots)",
                  int(counts.min(initial=0)), int(counts.max(initial=0)), len(self._boxes), reach, slots)
        return _LocalBoxes(slots, matrix, far, reach, r.x0 - reach, r.x0 + reach)

    def _after_failure(self, r: _Rounds, sol: dict[str, Any] | None, error: str | None) -> _Next:
        """The solver failed: with strict bounds after a relaxed solution, back to relaxed bounds with denser
        samples from that solution (not to the strict program again: with more samples it is harder still, and a
        taut path far outside the safe zone costs ``max_iter`` each); else done."""
        s = self.settings
        returned = r.extras.get("return_status", "unknown")
        if sol is not None:
            r.objective = float(sol["f"])
        if returned in _STOPPED or _clock() >= r.deadline:
            self._out_of_time(r)
            return _Next.DONE
        detail = error or f"{s.solver} returned {returned} after {r.extras.get('iter_count', '?')} iterations"
        r.extras["detail"] = detail
        log.info("smoother: %s failed (%s)", s.solver, detail)
        r.status = SmootherStatus.SOLVER_FAILED
        if r.strict and r.x_relaxed is not None and r.densified < s.max_densify:
            r.strict, r.densified, r.k, r.x0, r.strict_failed = False, r.densified + 1, 2 * r.k + 1, r.x_relaxed, True
            return _Next.RELAXED_DENSER
        return _Next.DONE

    def _out_of_time(self, r: _Rounds) -> None:
        """The time cap ended the rounds: say so, with the solver's own status and what the last round found."""
        s = self.settings
        last = r.extras.get("detail") if r.status is not SmootherStatus.SOLVER_FAILED else None
        r.status = SmootherStatus.TIME_CAP
        r.extras["detail"] = (f"{s.solver} stopped at the time cap of {s.max_time_s:g} s (max_time_s) after "
                              f"{r.iterations} iterations in {r.rounds} rounds, returning "
                              f"{r.extras.get('return_status', 'unknown')}" + (f"; the last round: {last}" if last
                                                                               else ""))
        log.info("smoother: %s", r.extras["detail"])

    def _after_solution(self, r: _Rounds, sol: dict[str, Any]) -> _Next:
        """A solution: put it exactly inside the bounds and under the length cap and judge the whole path; when it
        loses the clearance, strict bounds (after relaxed ones) or more samples, while rounds are left."""
        s, scene, N = self.settings, self.scene, self.settings.points
        r.objective = float(sol["f"])
        r.extras["lam_g"] = np.asarray(sol["lam_g"]).ravel()
        X = np.vstack([r.P0[0], np.asarray(sol["x"]).reshape(N - 2, scene.dimension), r.P0[-1]])
        if not np.all(np.isfinite(X)) or not apf.inside_bounds(X, scene.flight_bounds_min, scene.bounds_max,
                                                                 apf.TOLERANCE_M):
            r.status = SmootherStatus.OUT_OF_BOUNDS
            r.extras["detail"] = "a point left the workspace"
            return _Next.DONE
        # the solver keeps variable bounds and the length cap only to its tolerance: put the points exactly
        # inside and the length exactly under the cap, then judge the whole path, legs included
        r.X = X = _capped(np.clip(X, scene.flight_bounds_min, scene.bounds_max), r.P0, r.length_in)
        if r.trust is not None and r.recentred < MAX_RECENTRED:
            x, (lo, hi) = X[1:-1].ravel(), r.trust
            tight = ((x <= lo + 1e-6) & (lo > r.lbx)) | ((x >= hi - 1e-6) & (hi < r.ubx))
            if tight.any():                # the boxes were chosen for a reach the solution wants to leave
                r.recentred, r.x0 = r.recentred + 1, x
                return _Next.RECENTRED
        verdict = apf.judge_path(scene, np.vstack([r.head, X, r.tail]))
        clearance = verdict.min_clearance_m
        if verdict.ok:
            r.status = SmootherStatus.OK
            return _Next.DONE
        outside = apf.judge.bounds_problem(scene, np.vstack([r.head, X, r.tail]))
        if outside is not None:             # the floor's rule or the bounds: more samples cannot help
            r.status = SmootherStatus.OUT_OF_BOUNDS
            r.extras["detail"] = outside[2]
            return _Next.DONE
        r.status = SmootherStatus.CLEARANCE_LOST
        r.extras["detail"] = f"{clearance:.3f} m < {scene.clearance} m with {r.k} samples per segment"
        if r.relaxed and not r.strict_failed:
            # relaxed bounds let points slide to where the same field value is closer (edges, corners):
            # the strict program (u_safe away from the endpoints) at the same samples, from the initial path
            log.info("smoother: clearance %.3f m lost with relaxed bounds (k=%d): strict bounds", clearance, r.k)
            r.strict, r.x_relaxed, r.x0 = True, X[1:-1].ravel(), r.interior0
            return _Next.STRICT
        if r.densified >= s.max_densify:
            return _Next.DONE
        log.info("smoother: clearance %.3f m lost between samples (k=%d): densifying", clearance, r.k)
        r.densified, r.k, r.x0 = r.densified + 1, 2 * r.k + 1, X[1:-1].ravel()
        return _Next.DENSER

    def _result(self, r: _Rounds, raw: np.ndarray) -> SmootherResult:
        ok = r.status is SmootherStatus.OK
        build_time = self._pending_build_s
        self._pending_build_s = 0.0
        out = np.vstack([r.head, r.smoothed, r.tail]) if ok else raw
        r.extras["attempts"] = r.attempts
        return SmootherResult(path=out, status=r.status, solver=self.settings.solver, iterations=r.iterations,
                              objective=r.objective, build_time_s=build_time, solve_time_s=r.solve_time,
                              min_clearance_m=self.scene.geometry.path_clearance(out),
                              smoothness_after=bending_energy(r.smoothed) if ok else bending_energy(r.P0),
                              length_after_m=path_length(out), extras=r.extras,
                              smoothness_before=bending_energy(r.P0), length_before_m=path_length(raw))

    @staticmethod
    def _stats(solver: ca.Function) -> dict[str, Any]:
        try:
            stats = dict(solver.stats())
        except RuntimeError as e:   # sqpmethod cannot report stats after some QP failures
            return {"success": False, "return_status": f"no statistics ({str(e).splitlines()[0][:80]})"}
        keep = {}
        for key, value in stats.items():
            if isinstance(value, (bool, int, float, str)):
                keep[key] = value
        keep.setdefault("success", False)
        return keep


def _evaluation_points(P: np.ndarray, k: int) -> np.ndarray:
    """The program's evaluation points on the polyline ``P`` (its N points), in the order of its field
    constraints: the interior points, then sample ``t_j = j / (k + 1)`` of every segment for each j."""
    D = np.diff(P, axis=0)
    return np.vstack([P[1:-1], *[P[:-1] + t * D for t in np.arange(1, k + 1) / (k + 1)]])


def _capped(X: np.ndarray, P0: np.ndarray, length: float) -> np.ndarray:
    """``X`` (the solution), or the point ``P0 + t (X - P0)`` nearest it whose length is at most ``length``.

    The solver keeps the length cap to its tolerance (and the cap's smoothing ``eps`` lets it exceed by
    ``(N - 1) sqrt(eps)``); the polyline's length is convex in ``t`` and the initial path ``P0`` (points on the
    input path) is no longer than it, so a bisection on ``t`` finds the exact cap. The result is judged after.
    """
    if path_length(X) <= length:
        return X
    lo, hi = 0.0, 1.0
    for _ in range(60):
        t = 0.5 * (lo + hi)
        lo, hi = (t, hi) if path_length(P0 + t * (X - P0)) <= length else (lo, t)
    capped: np.ndarray = P0 + lo * (X - P0)
    return capped


def _cost_hessian(problem: SmoothingProblem) -> ca.Function:
    """``(x, p, lam_f, lam_g) -> lam_f * hess_x f``: the cost's exact Hessian (by AD), for convex-QP methods."""
    x, p, f, g = (problem.nlp[key] for key in ("x", "p", "f", "g"))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.numel())
    H = ca.hessian(f, x)[0] * lam_f
    return ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"],
                       ["hess_gamma_x_x"])


def smooth_path(scene: apf.Scene, path: np.ndarray, settings: SmootherSettings | None = None,
                safe_zone: apf.SafeZone | None = None) -> SmootherResult:
    """Smooth a planner's path (a :class:`Smoother` from the module's cache, built on first use, then solved;
    see it for the program). Re-planning the same scene with the same settings reuses the built program.

    Parameters
    ----------
    scene : apf.Scene
    path : numpy.ndarray
        ``(n, d)`` polyline from start to goal, metres.
    settings : SmootherSettings, optional
    safe_zone : apf.SafeZone, optional

    Returns
    -------
    SmootherResult
        ``build_time_s`` includes building the program (0 when it was reused).
    """
    return Smoother(scene, settings, safe_zone).solve(path)


