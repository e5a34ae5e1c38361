"""The minimum-snap stage: waypoints, time allocation, the QP and the feasibility loop."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

import apf
import apf.judge
from optplan.errors import InputError
from optplan.minsnap.allocation import Limits, profile_durations, retime
from optplan.minsnap.backends import ACTIVE_SET, BACKEND_ERRORS, BackendSet, QPSolution, QPStatus, fallback_solvers
from optplan.minsnap.basis import project_onto_equalities, rest_to_rest_peaks, solve_unconstrained
from optplan.minsnap.feasibility import FeasibilityReport, check_feasibility
from optplan.minsnap.qp import SnapQP, jerk_split
from optplan.minsnap.settings import MinsnapSettings
from optplan.minsnap.waypoints import (
    allocate_times,
    column_halfspaces,
    corridor_halfspaces,
    densify,
    direction_limits,
    select_waypoints,
    split_long_chords,
    time_lower_bound_scale,
)
from optplan.trajectory import Trajectory
from optplan.vehicle import VehicleProfile, load_vehicle

__all__ = ["MinsnapSettings", "MinsnapStatus", "MinsnapResult", "minimum_snap", "stop_and_go_durations"]

log = logging.getLogger(__name__)


class MinsnapStatus(StrEnum):
    """Outcome of :func:`minimum_snap`."""

    OK = "ok"
    PATH_COLLIDES = "infeasible: the input path itself breaks the clearance"
    LIMITS = "infeasible: vehicle limits still broken after the last time scaling"
    COLLISION = "infeasible: clearance still broken after the last waypoint insertion"
    OUT_OF_BOUNDS = "infeasible: the trajectory still leaves the workspace bounds after the last waypoint insertion"
    QP_FAILED = ("failed: no solution from the QP (infeasible at the slowest time allocation tried, every solver "
                 "stopped short, or a numerical failure; the reasons say which)")
    MAX_ITERATIONS = "infeasible: feasibility loop ran out of iterations"


@dataclass(frozen=True)
class MinsnapResult:
    """Result of :func:`minimum_snap`."""

    trajectory: Trajectory | None
    """The trajectory; None when none was found. Only trust it when :attr:`success`."""
    status: MinsnapStatus
    """What happened (``"ok"`` or a sentence)."""
    waypoints: np.ndarray
    """Waypoints of the last solve, ``(k, d)`` in the scene's dimension."""
    iterations: int
    """Iterations of the feasibility loop."""
    build_time_s: float
    """Time spent building problems (waypoints, corridor, matrices, cvxpy canonicalisation), s."""
    solve_time_s: float
    """Time spent in solves (QP or KKT), s."""
    feasibility: FeasibilityReport | None
    """Dense check of the final trajectory."""
    extras: dict[str, Any] = field(default_factory=dict)
    """``reasons`` (one sentence per fix, fallback or failure), ``qp_statuses`` (every solver call),
    ``solvers_used`` (the solver that answered, per QP solve), ``durations_scale`` (product of every time factor
    applied to the allocated durations), ``segments`` and ``qp_solver``."""

    @property
    def success(self) -> bool:
        return self.status is MinsnapStatus.OK

    @property
    def reasons(self) -> tuple[str, ...]:
        """One sentence per fix, fallback or failure, in order (``extras["reasons"]``)."""
        return tuple(self.extras.get("reasons", ()))

    @property
    def segments(self) -> int:
        """Segments of the last solve."""
        return int(self.extras.get("segments", max(len(self.waypoints) - 1, 0)))


def _allocate(path3: np.ndarray, idx: list[int], vehicle: VehicleProfile, settings: MinsnapSettings,
              dimension: int) -> np.ndarray:
    """Durations of the segments between the waypoints ``path3[idx]`` (``settings.allocation``), s."""
    w3 = path3[idx]
    trapezoid = allocate_times(w3, vehicle, settings.speed_fraction, settings.accel_fraction, settings.min_segment_s)
    if settings.allocation == "trapezoid":
        return trapezoid
    profile = profile_durations(path3, np.asarray(idx), vehicle, settings.limit_usage, settings.min_segment_s)
    limits = Limits.of(vehicle, settings.polygon_sides, dimension, settings.limit_usage)
    T, totals = retime(w3, (profile, trapezoid), limits, settings.shape(), iterations=settings.retime_iterations,
                       min_duration=settings.min_segment_s)
    log.debug("retimed allocation: %s s", " -> ".join(f"{t:.2f}" for t in totals))
    return T


_REFINED_TOLERANCE = 0.4
"""Factor on the waypoint tolerance when the QP at the retimed allocation is infeasible (dimensionless)."""


def _waypoints(path: np.ndarray, scene: apf.Scene, vehicle: VehicleProfile, settings: MinsnapSettings,
               tolerance_factor: float = 1.0, max_chord_m: float | None = None) -> np.ndarray:
    """Indices of the path points taken as waypoints: the judged simplification, long chords split (retimed)."""
    idx = select_waypoints(path, scene, settings.waypoint_tolerance_m * tolerance_factor, scene.leg_indices(path))
    if settings.allocation == "retimed":
        idx = split_long_chords(path, np.asarray(idx), max_chord_m or _max_chord(vehicle, settings), scene)
    return np.asarray(idx)


RETRY_CHORD_M = 2.0
"""Chord length of the second start of :func:`minimum_snap` after a slow-down for an infeasible QP, m."""
RETRY_MAX_SEGMENTS = 200
"""The second start is tried only when its waypoints make at most this many segments."""


def _max_chord(vehicle: VehicleProfile, settings: MinsnapSettings) -> float:
    if settings.max_chord_m is not None:
        return float(settings.max_chord_m)
    return max(vehicle.max_speed_xy ** 2 / (2 * vehicle.max_accel_xy), 4.0)


def stop_and_go_durations(w3: np.ndarray, vehicle: VehicleProfile, settings: MinsnapSettings,
                          dimension: int) -> np.ndarray:
    """Durations at which stopping at every waypoint on straight chords keeps the speed, accel and jerk limits."""
    sv, sa, sj = rest_to_rest_peaks(settings.degree, settings.boundary_order)
    diff = np.diff(w3, axis=0)
    L = np.linalg.norm(diff, axis=1)
    u = diff / np.maximum(L, 1e-12)[:, None]
    v, a = direction_limits(u, vehicle)
    j_xy, j_z = jerk_split(vehicle.max_jerk, dimension)   # the QP's jerk polygon and vertical bound
    j_xy *= math.cos(math.pi / settings.polygon_sides)
    with np.errstate(divide="ignore", invalid="ignore"):    # a vertical chord, a 2-D scene's zero vertical bound
        jl = np.minimum(j_xy / np.linalg.norm(u[:, :2], axis=1), np.where(u[:, 2] != 0, j_z / np.abs(u[:, 2]), np.inf))
    durations: np.ndarray = np.maximum.reduce([sv * L / v, np.sqrt(sa * L / a), np.cbrt(sj * L / jl),
                                               np.full(L.size, 1e-3)]) * 1.01
    return durations


_CLEARANCE_TOL = apf.TOLERANCE_M
"""Slack on the clearance comparison, m (as in the dense check)."""


def _geometry_broken(report: FeasibilityReport, scene: apf.Scene) -> bool:
    """Clearance or workspace bounds broken: a waypoint insertion, not a time scaling, can fix it."""
    return report.min_clearance_m < scene.clearance - _CLEARANCE_TOL or not report.inside_bounds


def _violation(report: FeasibilityReport, prefix: str) -> str:
    """The report's sentence starting with ``prefix`` (the prefix itself if there is none)."""
    return next((v for v in report.violations if v.startswith(prefix)), prefix)


def _insert_waypoint(path: np.ndarray, idx: list[int], i: int,
                     scene: apf.Scene) -> tuple[np.ndarray, list[int], str]:
    """Split segment ``i`` (path points ``idx[i]..idx[i+1]``) with a new waypoint.

    The middle path point between the two waypoints when both chords to it keep ``clearance`` (exact geometry),
    else the chord midpoint, inserted into the path. Returns the path, the waypoint indices and a note.
    """
    a, b = idx[i], idx[i + 1]
    if b - a >= 2:
        m = (a + b) // 2
        if apf.judge_path(scene, path[[a, m, b]]).ok:
            return path, idx[:i + 1] + [m] + idx[i + 1:], f"inserted path point {m} as a waypoint in segment {i}"
    mid = 0.5 * (path[a] + path[b])
    path = np.insert(path, a + 1, mid, axis=0)
    idx = [j + 1 if j > a else j for j in idx]
    idx.insert(i + 1, a + 1)
    return path, idx, f"inserted the chord midpoint of segment {i}"


def _solve_qp(solvers: BackendSet, T: np.ndarray, solver: str, options: dict[str, Any]) -> list[QPSolution]:
    """Solve with ``solver``; when it stops short (a limit, cycling, a backend error), with the next solver of
    :func:`~optplan.minsnap.backends.fallback_solvers` (user ``options`` go to ``solver`` only). Returns every
    solve tried, the answer last."""
    tried: list[QPSolution] = []

    def candidates() -> Iterator[str]:  # the fallbacks only when needed (listing them imports cvxpy)
        yield solver
        yield from fallback_solvers(solver)

    for name in candidates():
        try:
            sol = solvers.solve(T, name, options if name == solver else {})
        except BACKEND_ERRORS as e:
            log.warning("QP solver %s failed: %s", name, e)
            sol = QPSolution(QPStatus.STOPPED, None, name, f"solver error ({type(e).__name__}: {e})")
        tried.append(sol)
        if sol.status is not QPStatus.STOPPED:
            break
    return tried


def _time_scale_for(report: FeasibilityReport) -> float:
    r = report.ratios
    k = max(r["speed_xy"], r["speed_up"], r["speed_down"], 1.0)
    k = max(k, math.sqrt(max(r["accel_xy"], r["accel_up"], r["accel_down"], 1.0)))
    k = max(k, math.cbrt(max(r["jerk"], 1.0)))
    # thrust, tilt and body rates fall monotonically as acceleration and jerk shrink; a square root step
    k = max(k, math.sqrt(max(r["thrust_max"], r["thrust_min"], r["tilt"], 1.0)), math.cbrt(max(r["body_rate"], 1)))
    return k


def _usage_factor(report: FeasibilityReport, usage: float) -> float:
    """The exact time scale ``max(r_v, sqrt(r_a), cbrt(r_j)) / usage`` that puts a trajectory's speed,
    acceleration or jerk peak (``r``: the dense check's peak ratios) at ``usage`` of its limit."""
    r = report.ratios
    return max(max(r["speed_xy"], r["speed_up"], r["speed_down"]) / usage,
               math.sqrt(max(r["accel_xy"], r["accel_up"], r["accel_down"]) / usage), math.cbrt(r["jerk"] / usage))


def _tightened(traj: Trajectory, report: FeasibilityReport, scene: apf.Scene, vehicle: VehicleProfile,
               settings: MinsnapSettings) -> tuple[Trajectory, FeasibilityReport, float]:
    """A feasible trajectory compressed in time until its peaks reach ``settings.limit_usage`` of the limits.

    The QP keeps its limits at samples and inside polygons, so a feasible solution has slack against the true
    limits; the exact time scaling ``t -> k t`` with ``k = max(r_v, sqrt(r_a), cbrt(r_j)) / usage`` (``r`` the
    dense check's peak ratios) removes it without changing the geometry. Thrust, tilt and body rates do not scale
    exactly, so the result is checked again and kept only when it passes (else a milder ``sqrt(k)``, else the
    input). Returns the trajectory, its report and the factor applied (1 when none).
    """
    k = _usage_factor(report, settings.limit_usage) * settings.time_margin
    for factor in (k, math.sqrt(k)):
        if factor >= 0.99:
            break
        candidate = traj.time_scaled(factor)
        checked = check_feasibility(candidate, scene, vehicle, settings.check_dt_s)
        if checked.feasible:
            return candidate, checked, factor
    return traj, report, 1.0


def minimum_snap(scene: apf.Scene, path: np.ndarray, vehicle: VehicleProfile | None = None,
                 settings: MinsnapSettings | None = None) -> MinsnapResult:
    """A dynamically feasible minimum-snap trajectory along ``path`` that keeps the scene's clearance.

    Steps: waypoints from the path (Ramer-Douglas-Peucker, every chord checked by exact geometry; long chords get
    path points as extra waypoints); durations from the retimed allocation of :mod:`optplan.minsnap.allocation` (a
    speed profile along the path, then local retiming to ``settings.limit_usage`` of the limits), or a rest-to-rest
    trapezoid per segment (``settings.allocation="trapezoid"``); the QP of :class:`~optplan.minsnap.qp.SnapQP`
    (minimise the integral of squared snap over piecewise polynomials in normalised time, subject to waypoints,
    continuity up to ``settings.continuity``, rest at both ends, corridor half-spaces, bounds and
    speed/acceleration/jerk limits at sampled times; from a low start or to a low goal the take-off and landing
    points are waypoints, the vertical legs' segments stay in a polygonal column inside the judge's climb and
    descent columns and the others above the flight band: :func:`_columns`); then a dense check
    (:func:`check_feasibility`) and a fix: a collision inserts a waypoint (a path point, else the chord midpoint)
    into the segment of the closest approach, leaving the workspace bounds (or going below the flight band outside
    the columns) one into the segment of the first sample outside them, and solves again (the
    durations re-allocated for the new waypoints keep every slow-down found so far); a dynamics violation scales
    time exactly (``t -> k t``: velocity / k, acceleration / k^2, jerk / k^3), and a feasible trajectory is
    compressed the same way until its peaks reach ``settings.limit_usage`` of the limits (:func:`_tightened`). A
    (primal) infeasible QP at the retimed allocation first takes more waypoints (a ``0.4`` of the tolerance), then
    scales all durations by ``settings.infeasible_time_scale`` (before the last tries at least to the stop-and-go
    durations of :func:`stop_and_go_durations`); a solver that stops short (iteration or time limit, cycling, a
    numerical failure) is followed by another one (:func:`~optplan.minsnap.backends.fallback_solvers`), said in
    ``extras["reasons"]``; an allocation that the limits rule out by
    :func:`~optplan.minsnap.waypoints.time_lower_bound_scale` is scaled before any QP is solved. When time was
    scaled for an infeasible QP, a second start with every chord split to at most :data:`RETRY_CHORD_M` (more
    polynomial pieces: room for the corridor and the jerk limit where the path hugs an obstacle) runs the same loop,
    and the faster feasible trajectory is kept (on the taut maze path of ``tests/optplan/minsnap/test_solve.py``: 6.22 s
    -> 5.64 s).

    The loop is a short driver of steps that each act on one :class:`_Run` and return the next step:
    :func:`_build` (allocate, build the QP), :func:`_solve` (one iteration), :func:`_on_infeasible` (more
    waypoints or slower), :func:`_check` (dense check, exact time scaling, compression) and :func:`_insert`
    (a waypoint where the geometry breaks); every action is said in ``extras["reasons"]``.

    Parameters
    ----------
    scene : apf.Scene
    path : array, shape (n, d)
        Collision-free path in the scene's dimension (2-D scenes fly at ``scene.altitude``).
    vehicle : VehicleProfile, optional
        Default: the scene's vehicle, else ``px4-default``.
    settings : MinsnapSettings, optional

    Returns
    -------
    MinsnapResult
        ``success`` only when the final trajectory passes the dense check. A numerical failure of a backend is
        a status (:attr:`MinsnapStatus.QP_FAILED`, the reason in ``extras["reasons"]``), never an exception.

    Raises
    ------
    InputError
        On bad settings or a bad path.
    """
    settings = settings or MinsnapSettings()
    vehicle = vehicle if vehicle is not None else load_vehicle(scene.vehicle, source=scene.source)
    path = np.asarray(path, dtype=float)
    d = scene.dimension
    if path.ndim != 2 or path.shape[1] != d or len(path) < 2 or not np.all(np.isfinite(path)):
        raise InputError("minimum_snap", "path", list(path.shape), f"expected a finite (n >= 2, {d}) array")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])
    path = path[keep]
    if len(path) < 2:
        raise InputError("minimum_snap", "path", "one point", "start and goal coincide")
    t_build = time.perf_counter()
    verdict = apf.judge_path(scene, path)
    if not verdict.ok:
        return MinsnapResult(None, MinsnapStatus.PATH_COLLIDES, path[[0, -1]], 0, time.perf_counter() - t_build,
                             0.0, None, {"reasons": [f"the input path {verdict.problem}: {verdict.detail}"]})
    path, lifted = _off_the_floor(path, scene, settings.bounds_margin_m)
    if settings.allocation == "retimed":    # path points to take as extra waypoints along long chords
        path = densify(path, _max_chord(vehicle, settings) / 2)
    idx = _waypoints(path, scene, vehicle, settings)
    prepare_s = time.perf_counter() - t_build
    run = _drive(_Run(scene, vehicle, settings, path, idx.tolist()))
    run.build_s += prepare_s
    if run.slowed and settings.allocation == "retimed" and _max_chord(vehicle, settings) > RETRY_CHORD_M:
        idx = _waypoints(path, scene, vehicle, settings, max_chord_m=RETRY_CHORD_M)
        if len(run.idx) < len(idx) <= RETRY_MAX_SEGMENTS + 1:   # a second start: more pieces, more freedom
            run = _faster_of(run, _drive(_Run(scene, vehicle, settings, path, idx.tolist())))
    if lifted:
        run.reasons.insert(0, f"{lifted} path points raised to {settings.bounds_margin_m:g} m above the flight "
                              "band's floor (room for the trajectory between the QP's samples)")
    return run.result()


def _off_the_floor(path: np.ndarray, scene: apf.Scene, margin: float) -> tuple[np.ndarray, int]:
    """The path with its points between the take-off and landing points (:meth:`apf.Scene.leg_indices`) raised to at
    least ``margin`` above the flight band's floor, when the judge passes it so; else the path. Returns the path and
    the number of points raised.

    The QP keeps its sampled positions above the lowest waypoint, so a path lying on the band's floor (a safe-zone
    walk or moving points clipped to it, a chord between a low start's take-off point and a low goal's landing
    point) gave trajectories that dipped micrometres below the floor between the samples, which the judge refuses.
    """
    if scene.dimension != 3 or margin <= 0:
        return path, 0
    band = float(scene.flight_bounds_min[2])
    up, down = scene.leg_indices(path)
    k = np.arange(len(path))
    low = (k > up) & (k < down) & (path[:, 2] < band + margin)
    if not low.any():
        return path, 0
    lifted = path.copy()
    lifted[low, 2] = min(band + margin, float(scene.bounds_max[2]))
    return (lifted, int(low.sum())) if apf.judge_path(scene, lifted).ok else (path, 0)


def _duration(run: _Run) -> float:
    """The duration of a successful run's trajectory."""
    assert run.traj is not None   # a run whose status is OK has its trajectory
    return run.traj.duration


def _faster_of(first: _Run, second: _Run) -> _Run:
    """The second start when it is feasible and faster, else the first; both runs' reasons and times in it."""
    kept = second.status is MinsnapStatus.OK and (first.status is not MinsnapStatus.OK
                                                  or _duration(second) < _duration(first))

    def outcome(run: _Run) -> str:
        return run.status.value + (f", {run.traj.duration:.2f} s" if run.traj is not None else "")

    note = (f"second start (chords of at most {RETRY_CHORD_M:g} m, {len(second.idx) - 1} segments): "
            f"{outcome(second)}; {'kept' if kept else 'not kept'} (first start: {outcome(first)})")
    best = second if kept else first
    best.reasons = first.reasons + [note] + (second.reasons if kept else [])
    best.qp_statuses = first.qp_statuses + second.qp_statuses
    best.build_s, best.solve_s = first.build_s + second.build_s, first.solve_s + second.solve_s
    return best


def _drive(run: _Run) -> _Run:
    """Run the steps from :func:`_build` until one says it is done."""
    step: _Step | None = _build
    while step is not None:    # each step does one thing and says what comes next
        step = step(run)
    return run


_Step = Callable[["_Run"], "_Step | None"]
"""A step of :func:`minimum_snap`'s loop: it acts on the run and returns the next step, or None when done."""


@dataclass
class _Run:
    """What the steps of one :func:`minimum_snap` call read and change."""

    scene: apf.Scene
    vehicle: VehicleProfile
    settings: MinsnapSettings
    path: np.ndarray
    """The (densified) path; waypoint insertions may add chord midpoints."""
    idx: list[int]
    """Indices of the waypoints in :attr:`path`."""
    T: np.ndarray = field(default_factory=lambda: np.zeros(0))
    time_scale: float = 1.0
    """Product of every factor applied to the allocated durations, kept across re-allocations."""
    qp: SnapQP | None = None
    corridor: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    """The QP's half-spaces per segment (corridor and columns), kept for the free knots (:func:`_free_knots`)."""
    bounds: tuple[np.ndarray, np.ndarray] | None = None
    """The QP's position bounds."""
    solvers: BackendSet | None = None
    """The QP's backends, kept across the iterations of one waypoint set (warm starts)."""
    traj: Trajectory | None = None
    report: FeasibilityReport | None = None
    status: MinsnapStatus = MinsnapStatus.MAX_ITERATIONS
    iterations: int = 0
    refined: bool = False
    """Whether the waypoints were already refined once after an infeasible QP."""
    slowed: bool = False
    """Whether time was scaled for an infeasible QP (then :func:`minimum_snap` tries a second start)."""
    reasons: list[str] = field(default_factory=list)
    qp_statuses: list[str] = field(default_factory=list)
    solvers_used: list[str] = field(default_factory=list)
    build_s: float = 0.0
    solve_s: float = 0.0

    @property
    def waypoints(self) -> np.ndarray:
        return self.path[self.idx]

    @property
    def last_iteration(self) -> bool:
        return self.iterations >= self.settings.max_iterations

    def scale_time(self, k: float, reason: str) -> None:
        self.T = self.T * k
        self.time_scale *= k
        self.reasons.append(reason)

    def fail(self, status: MinsnapStatus, reason: str) -> None:
        self.status = status
        self.reasons.append(reason)

    def result(self) -> MinsnapResult:
        s = self.settings
        log.info("minimum snap: %s after %d iterations (%s)", self.status.value, self.iterations,
                 "; ".join(self.reasons))
        wps = self.waypoints
        return MinsnapResult(self.traj, self.status, wps.copy(), self.iterations, self.build_s, self.solve_s,
                             self.report, {"reasons": self.reasons, "qp_statuses": self.qp_statuses,
                                           "segments": len(wps) - 1 if self.traj is None else
                                           self.traj.n_segments, "durations_scale": self.time_scale,
                                           "solvers_used": self.solvers_used,
                                           "qp_solver": s.qp_solver if s.constrained else "direct KKT"})


def _build(run: _Run) -> _Step:
    """Allocate durations for the waypoints (scaled by every slow-down so far) and build the QP."""
    t0 = time.perf_counter()
    s, scene, wps = run.settings, run.scene, run.waypoints
    w3 = scene.lift(wps)
    run.T = _allocate(scene.lift(run.path), run.idx, run.vehicle, s, scene.dimension) * run.time_scale
    k_lb = time_lower_bound_scale(w3, run.T, run.vehicle)
    if k_lb > 1:   # the limits rule this allocation out: scale before any solver sees it
        k_lb *= s.time_margin
        run.scale_time(k_lb, f"allocation below the limits' lower bound on time: time x{k_lb:.3f} before the QP")
    if s.constrained:
        corridor = corridor_halfspaces(wps[:-1], wps[1:], scene, s.corridor_planes, s.corridor_reach_m)
        # the margin inside the bounds, but never past a waypoint (a path kept just above the floor)
        low = np.minimum(scene.flight_bounds_min + s.bounds_margin_m, wps.min(axis=0))
        high = np.maximum(scene.bounds_max - s.bounds_margin_m, wps.max(axis=0))
        run.corridor, run.bounds = _columns(run, corridor, low), (low, high)
        run.qp = SnapQP(w3, run.T, run.corridor, run.bounds, scene.dimension, run.vehicle, s.shape())
        run.solvers = BackendSet(run.qp)
        try:
            run.solvers.prepare(s.qp_solver, dict(s.solver_options))
        except BACKEND_ERRORS as e:   # the solve meets it again and falls back to another solver
            log.warning("preparing %s failed: %s", s.qp_solver, e)
    run.build_s += time.perf_counter() - t0
    return _solve


COLUMN_SHARE = 0.8
"""Share of :data:`apf.judge.CLIMB_RADIUS_M` that the QP's column around a vertical take-off or landing leg is
wide (the radius of the polygon's inscribed circle): room for the trajectory between the QP's samples."""


def _columns(run: _Run, corridor: list[tuple[np.ndarray, np.ndarray]],
             low: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The corridor with the ground rule of a plan from a low start or to a low goal (:meth:`apf.Scene.leg_indices`).

    A segment of the vertical take-off (landing) leg stays in a polygonal prism within the judge's climb (descent)
    column; every other segment keeps z at least the flight band (less nothing: its waypoints are in the band,
    the margin as for the bounds), since the QP's own bounds go down to the low start's or goal's height.
    """
    scene, idx = run.scene, run.idx
    up, down = scene.leg_indices(run.path)
    if (up, down) == (0, len(run.path) - 1):
        return corridor
    sides, radius = run.settings.polygon_sides, COLUMN_SHARE * apf.judge.CLIMB_RADIUS_M
    inner = [k for k in idx if up <= k <= down]
    floor = min(float(scene.flight_bounds_min[2]) + run.settings.bounds_margin_m,
                float(run.path[inner, 2].min()))
    out = []
    for k, (N, e) in enumerate(corridor):
        if idx[k + 1] <= up or idx[k] >= down:
            leg = scene.takeoff_leg if idx[k + 1] <= up else scene.landing_leg
            extra = column_halfspaces(leg.base, radius, sides)
            if leg.ground:          # in its column the leg keeps the clearance from the others only
                N, e = _leg_corridor(run, leg.clear_of, k)
        elif floor > low[2]:
            extra = (np.array([[0.0, 0.0, -1.0]]), np.array([-floor]))
        else:
            extra = (np.zeros((0, 3)), np.zeros(0))
        out.append((np.vstack([np.reshape(N, (-1, 3)), extra[0]]), np.concatenate([np.reshape(e, -1), extra[1]])))
    return out


def _leg_corridor(run: _Run, others: apf.ObstacleSet | None, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The corridor of waypoint segment ``k`` of a take-off or landing leg: the supporting planes of the obstacles
    the leg does not rise from (``others``; none: no plane)."""
    if others is None or not others:
        return np.zeros((0, 3)), np.zeros(0)
    a, b = run.waypoints[k:k + 1], run.waypoints[k + 1:k + 2]
    (N, e), = others.planes(a, b, run.scene.clearance, run.settings.corridor_planes, run.settings.corridor_reach_m)
    return -N, -e


def _solve(run: _Run) -> _Step | None:
    """One iteration: solve the QP (or the equality-only problem) at the current durations."""
    if run.last_iteration:
        return None
    run.iterations += 1
    s = run.settings
    t0 = time.perf_counter()
    try:
        if run.qp is None:
            run.traj = solve_unconstrained(run.scene.lift(run.waypoints), run.T, s.degree, s.continuity,
                                           s.boundary_order)
            return _check
        assert run.solvers is not None   # built with the QP (_build)
        tried = _solve_qp(run.solvers, run.T, s.qp_solver, dict(s.solver_options))
        run.qp_statuses += [str(t) for t in tried]
        last = tried[-1]
        run.solvers_used.append(last.solver)
        if len(tried) > 1:
            run.reasons.append(f"QP {tried[0]} ({tried[0].solver}): fell back to "
                               + ", then ".join(f"{t.solver} ({t})" for t in tried[1:]))
        if last.status is QPStatus.STOPPED:
            run.fail(MinsnapStatus.QP_FAILED, "QP: every solver stopped short of a solution ("
                     + "; ".join(f"{t.solver} {t}" for t in tried) + ")")
            return None
        if last.status is QPStatus.INFEASIBLE:
            return _on_infeasible(run, str(last))
        assert last.x is not None        # neither stopped nor infeasible: solved, with a finite point
        run.traj = _trajectory(run, last.x)
        return _check
    except BACKEND_ERRORS as e:
        run.fail(MinsnapStatus.QP_FAILED, f"{'QP' if s.constrained else 'direct KKT solve'} failed: {e}")
        log.warning("minimum snap: %s", run.reasons[-1])
        return None
    finally:
        run.solve_s += time.perf_counter() - t0


def _trajectory(run: _Run, x: np.ndarray) -> Trajectory:
    """The QP's solution projected exactly onto the equalities (waypoints, continuity, rest) as a trajectory."""
    assert run.qp is not None   # called only after a QP solve
    return _projected(run.qp, x, run.T.copy(), run.scene)


def _projected(qp: SnapQP, x: np.ndarray, durations: np.ndarray, scene: apf.Scene) -> Trajectory:
    """``qp``'s solution ``x`` projected exactly onto its equalities, flown over ``durations`` (a 2-D scene's at its
    altitude)."""
    coeffs = project_onto_equalities(x, qp.A, qp.b).reshape(qp.S, 3, qp.n)
    if scene.dimension == 2:
        coeffs[:, 2, :] = 0.0
        coeffs[:, 2, 0] = scene.altitude
    return Trajectory(durations, coeffs)


def _on_infeasible(run: _Run, st: str) -> _Step | None:
    """A (primal) infeasible QP: more waypoints once (retimed: the corridor binds), else slow down."""
    s = run.settings
    if run.last_iteration:
        run.fail(MinsnapStatus.QP_FAILED, f"QP {st} at the last time allocation")
        return None
    if s.allocation == "retimed" and not run.refined:   # follow the path closely before slowing down
        run.refined = True
        finer = _waypoints(run.path, run.scene, run.vehicle, s, _REFINED_TOLERANCE)
        merged = sorted(set(run.idx) | set(finer.tolist()))
        if len(merged) > len(run.idx):
            run.idx = merged
            run.reasons.append(f"QP {st}: more waypoints ({_REFINED_TOLERANCE:g} of the tolerance)")
            return _build
    k, stop_and_go = s.infeasible_time_scale, False
    if run.iterations >= s.max_iterations - 2:   # the last tries: at least the stop-and-go durations
        safe = stop_and_go_durations(run.scene.lift(run.waypoints), run.vehicle, s, run.scene.dimension)
        if np.any(run.T * k < safe):
            k, stop_and_go = float(np.max(safe / run.T)), True
    run.slowed = True
    run.scale_time(k, f"QP {st}: time x{k:.2f}" + (" (stop-and-go allocation)" if stop_and_go else ""))
    return _solve


def _check(run: _Run) -> _Step | None:
    """Check densely; a dynamics violation scales time exactly (an iteration each, no new solve)."""
    s, scene = run.settings, run.scene
    assert run.traj is not None   # set by the solve before the check
    while True:
        run.report = check_feasibility(run.traj, scene, run.vehicle, s.check_dt_s)
        if run.report.feasible or _geometry_broken(run.report, scene) or run.last_iteration:
            break
        k = _time_scale_for(run.report) * s.time_margin
        run.traj = run.traj.time_scaled(k)
        run.scale_time(k, f"{run.report.violations[0]}: time x{k:.3f}")
        run.T = run.traj.durations.copy()
        run.iterations += 1
    if run.report.feasible:
        run.traj, run.report, k = _tightened(run.traj, run.report, scene, run.vehicle, s)
        if k < 1:
            run.time_scale *= k
            run.reasons.append(f"slack to {s.limit_usage:g} of the limits: time x{k:.3f}")
        run.status = MinsnapStatus.OK
        run.reasons.append("feasible")
        return _free_knots if s.free_knots > 1 and s.constrained else None
    if not _geometry_broken(run.report, scene):
        run.status = MinsnapStatus.LIMITS      # no iteration left for another time scaling
        return None
    return _insert


KNOT_SCALES = (0.75, 1.05)
"""Range of the time scale :func:`_free_knots` searches (dimensionless)."""
KNOT_QP_ITERATIONS = 10
"""Active-set iterations a solve of :func:`_free_knots` may take (more: taken as infeasible, a slower scale). With a
cap of 20, the solves that succeeded took 1 to 16 from the last one's working set and the others ran to the cap; on
the TOPP-RA table's scenes (px4-default, 2 pieces) a cap of 10 against 20 gave 1.3503 against 1.3487 times TOPP-RA
in geometric mean, minimum snap's median time 79 against 81 ms in one run (6: 1.3533, 63 ms)."""


def _free_knots(run: _Run) -> _Step | None:
    """A faster trajectory through the same waypoints, when there is one: each segment cut into
    ``settings.free_knots`` pieces of equal time whose joins (the knots) are free, not waypoints; the QP with the
    same corridor, bounds and limits solved at the durations scaled by the least factor at which it solves
    (bisection in :data:`KNOT_SCALES`, ``settings.knot_bisections`` solves by the active set of at most
    :data:`KNOT_QP_ITERATIONS` iterations each: one that stops short counts as no solution); that solution checked
    densely and compressed or stretched to ``settings.limit_usage`` of the limits (with ``settings.time_margin``,
    as :func:`_tightened` compresses the one-piece trajectory); kept when it passes and is faster. The pieces are
    not waypoint segments: ``settings.min_segment_s`` bounds the segments, not them.

    Why it is faster: a single polynomial from rest to rest cannot follow the jerk-limited optimum's bang-bang
    jerk, pieces can, and where the knots are free the limits alone shape them (on an 8 m hop at px4-default's
    limits, bisecting the least time at which a QP over 1, 2, 4, 8 free pieces with the limits at 24 samples a
    piece is feasible gave 1.16, 1.09, 1.06, 1.03 times the jerk-limited optimum).
    """
    s, scene, traj, m = run.settings, run.scene, run.traj, run.settings.free_knots
    assert traj is not None and run.bounds is not None   # after a feasible check of a constrained QP's solution
    S = traj.n_segments
    T = np.repeat(traj.durations / m, m)
    knots = np.full((S * m + 1, 3), np.nan)              # NaN: a free knot
    knots[::m] = scene.lift(run.waypoints)
    corridor = [run.corridor[i // m] for i in range(S * m)]
    t0 = time.perf_counter()
    qp = SnapQP(knots, T, corridor, run.bounds, scene.dimension, run.vehicle, s.shape())
    solvers = BackendSet(qp)
    t1 = time.perf_counter()
    run.build_s += t1 - t0
    lo, hi = KNOT_SCALES
    best: np.ndarray | None = None
    for _ in range(s.knot_bisections):
        k = 0.5 * (lo + hi)
        try:
            sol = solvers.solve(T * k, ACTIVE_SET, {"max_iter": KNOT_QP_ITERATIONS})
        except BACKEND_ERRORS:
            sol = None
        if sol is not None and sol.x is not None and sol.status in (QPStatus.OPTIMAL, QPStatus.INACCURATE):
            hi, best = k, sol.x
        else:
            lo = k
    run.solve_s += time.perf_counter() - t1
    if best is None:
        return None
    candidate = _to_usage(_projected(qp, best, T * hi, scene), scene, run.vehicle, s)
    if candidate is None or candidate[0].duration >= traj.duration:
        return None
    run.reasons.append(f"{m} pieces a segment, free knots: {traj.duration:.2f} s -> {candidate[0].duration:.2f} s")
    run.time_scale *= candidate[0].duration / traj.duration
    run.traj, run.report = candidate
    return None


def _to_usage(traj: Trajectory, scene: apf.Scene, vehicle: VehicleProfile,
              settings: MinsnapSettings) -> tuple[Trajectory, FeasibilityReport] | None:
    """``traj`` scaled in time so that its peaks reach ``settings.limit_usage`` of the limits, less
    ``settings.time_margin`` (faster or slower: the exact factor of :func:`_tightened`), with its dense check, when
    it passes (else a second scaling by the check's own factor); None when it breaks the geometry or still the
    limits."""
    report = check_feasibility(traj, scene, vehicle, settings.check_dt_s)
    if _geometry_broken(report, scene):
        return None
    k = _usage_factor(report, settings.limit_usage) * settings.time_margin
    for _ in range(2):
        traj = traj.time_scaled(k)
        report = check_feasibility(traj, scene, vehicle, settings.check_dt_s)
        if report.feasible:
            return traj, report
        k = _time_scale_for(report) * settings.time_margin
    return None


def _insert(run: _Run) -> _Step | None:
    """Clearance or bounds broken: a waypoint into the segment where it breaks, then build again."""
    report, traj = run.report, run.traj
    assert report is not None and traj is not None   # after a check (_check)
    clearance_broken = report.min_clearance_m < run.scene.clearance - _CLEARANCE_TOL
    run.status = MinsnapStatus.COLLISION if clearance_broken else MinsnapStatus.OUT_OF_BOUNDS
    # act where the geometry breaks: the segment that leaves the bounds first, the closest approach
    bad: dict[int, str] = {}
    if not report.inside_bounds:
        assert report.bounds_exit_t_s is not None   # a report outside the bounds says when it left them
        bad[traj.segment_at(report.bounds_exit_t_s)] = _violation(report, "leaves the workspace bounds")
    if clearance_broken:
        bad.setdefault(traj.segment_at(report.min_clearance_t_s), _violation(report, "clearance"))
    if run.last_iteration:
        run.reasons.append("; ".join(bad.values()) + ": no iteration left for a waypoint insertion")
        return None
    for i in sorted(bad, reverse=True):   # from the last segment, so the indices before it stay valid
        run.path, run.idx, note = _insert_waypoint(run.path, run.idx, i, run.scene)
        run.reasons.append(f"{bad[i]}: {note}")
    return _build
