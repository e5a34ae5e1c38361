"""What one cell of a suite does: run one method on one scene and measure it the same way for every method.

Every method's geometric path is judged by exact segment clearance (:func:`apf.judge_path`) and its
trajectory, when it makes one, by :func:`optplan.minsnap.check_feasibility` with the same vehicle profile. The
smoothness of every path is the bending energy of the path resampled to 100 points by arc length, so that
methods with different point counts compare; the snap integral is ``integral |d^4 x / dt^4|^2 dt``.
"""

from __future__ import annotations

import importlib
import json
import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from apf import Scene, judge_path, path_length, scene_from_dict
from comparisons.suite import Method

__all__ = ["Cell", "run_cell", "run_ompl", "peer_available", "ompl_seed"]

log = logging.getLogger(__name__)

_PEER_MODULES = {"ompl": "ompl", "rotorpy-minsnap": "rotorpy", "minsnap-trajectories": "minsnap_trajectories",
                 "toppra": "toppra"}
_STORED_POINTS = 80
_SMOOTHNESS_POINTS = 100


@dataclass(frozen=True)
class Cell:
    """One (scene, method) pair of a suite, picklable, self-contained (the scene travels as its mapping).

    Attributes
    ----------
    cell_id : str
        ``"<scene>|<method label>"``, the key of ``--resume``.
    suite : str
    scene_name : str
    scene : dict
        The scene mapping (scene-file format).
    provenance : dict
        ``family`` and ``seed`` of a generated scene.
    method : Method
    scene_index, method_index : int
        Positions in the suite (the report's order).
    time_budget_s : float
        Wall-time budget, seconds.
    cell_hash : str
        Fingerprint of the scene and the method's settings (:func:`comparisons.runner.cell_hash`), stored in the
        row so that ``--resume`` re-runs a cell whose scene or method was edited.
    """

    cell_id: str
    suite: str
    scene_name: str
    scene: dict
    provenance: dict
    method: Method
    scene_index: int
    method_index: int
    time_budget_s: float
    cell_hash: str = ""


def peer_available(name: str) -> bool:
    """True when the peer's package imports (``ompl``, ``rotorpy-minsnap``, ``minsnap-trajectories``)."""
    try:
        importlib.import_module(_PEER_MODULES[name])
    except Exception:
        return False
    return True


def _compact(points: np.ndarray | None) -> str:
    """At most ``_STORED_POINTS`` points (endpoints kept), millimetres, as compact JSON."""
    if points is None or len(points) == 0:
        return ""
    points = np.asarray(points, dtype=float)
    if len(points) > _STORED_POINTS:
        idx = np.unique(np.linspace(0, len(points) - 1, _STORED_POINTS).round().astype(int))
        points = points[idx]
    return json.dumps(np.round(points, 3).tolist(), separators=(",", ":"))


def _path_metrics(scene: Scene, path: np.ndarray) -> dict[str, Any]:
    from optplan.smoother.measures import bending_energy, resample

    path = np.asarray(path, dtype=float)
    clear = scene.geometry.path_clearance(path)
    return {"path_points": len(path), "path_length_m": path_length(path), "min_clearance_m": clear,
            "smoothness": bending_energy(resample(path, _SMOOTHNESS_POINTS)) if len(path) > 1 else 0.0,
            "path": _compact(path)}


def _path_ok(scene: Scene, path: np.ndarray) -> bool:
    path = np.asarray(path, dtype=float)
    if np.linalg.norm(path[0] - scene.start) > 1e-6 or np.linalg.norm(path[-1] - scene.goal) > 1e-6:
        return False
    return judge_path(scene, path).ok


def _trajectory_metrics(scene: Scene, traj: Any, vehicle: Any) -> dict[str, Any]:
    """Judge a trajectory (optplan's or a peer's, as an optplan Trajectory) by the same checks."""
    from optplan.minsnap import check_feasibility

    rep = check_feasibility(traj, scene, vehicle)
    n = max(int(math.ceil(traj.duration / 0.005)), 200) + 1
    t = np.linspace(0.0, traj.duration, n)
    snap = traj.evaluate(t, 4)
    snap_integral = float(np.trapezoid(np.sum(snap ** 2, axis=1), t))
    samples = traj.evaluate(np.linspace(0.0, traj.duration, _STORED_POINTS), 0)[:, : scene.dimension]
    return {"segments": int(traj.n_segments), "duration_s": float(traj.duration), "snap_integral": snap_integral,
            "feasible": bool(rep.feasible), "traj_min_clearance_m": float(rep.min_clearance_m),
            "max_speed_mps": float(rep.max_speed_mps), "max_accel_mps2": float(rep.max_accel_mps2),
            "violations": "; ".join(rep.violations), "trajectory": _compact(samples)}


# ---------------------------------------------------------------------------------------------------- optplan
def _settings(method: Method):
    from comparisons.suite import PAPER_METHODS
    from optplan.minsnap import MinsnapSettings
    from optplan.pipeline import PlanSettings
    from optplan.planners import ShortenSettings
    from optplan.smoother import SmootherSettings

    solver, qp = method.get("smoother_solver"), method.get("qp_solver")
    planner = method.get("planner", "auto")
    paper = PAPER_METHODS.get(planner)      # the paper's method as published: its own path, not shortened
    return PlanSettings(planner=planner if paper is None else paper[1],
                        shorten=ShortenSettings() if paper is None else None,
                        smoother=SmootherSettings(points=int(method.get("points", 100)), solver=solver)
                        if solver else None,
                        minsnap=MinsnapSettings(qp_solver=qp) if qp else None)


def _run_optplan(scene: Scene, method: Method) -> dict[str, Any]:
    from optplan.pipeline import plan

    res = plan(scene, _settings(method))
    stages = [s for s in (res.planner, res.smoother, res.minsnap) if s is not None]
    row: dict[str, Any] = {
        "status": res.status.value if res.success else f"{res.status.value} ({res.reason})",
        "success": bool(res.success),
        "build_time_s": sum(float(s.build_time_s) for s in stages),
        "solve_time_s": sum(float(s.solve_time_s) for s in stages),
        "planner_time_s": res.timings_s.get("planner", ""), "smoother_time_s": res.timings_s.get("smoother", ""),
        "minsnap_time_s": res.timings_s.get("minsnap", ""), "iterations": res.planner.iterations,
        "planner_length_m": path_length(res.planner.path),
        "method_used": res.planner.method,
    }
    row.update(_path_metrics(scene, res.final_path))
    if res.minsnap is not None and res.minsnap.trajectory is not None:
        row.update(_trajectory_metrics(scene, res.minsnap.trajectory, res.vehicle))
        if res.success and peer_available("toppra"):   # the time-optimal peer on the same smoothed path
            from comparisons.toppra_peer import toppra_duration

            row["toppra_duration_s"] = toppra_duration(scene.lift(res.final_path), res.vehicle)
            row["duration_vs_toppra"] = res.minsnap.trajectory.duration / row["toppra_duration_s"]
        if method.get("fly") and res.success:
            from optplan.fly import fly

            row["flight"] = json.dumps(fly(res.minsnap.trajectory, scene, res.vehicle).summary(),
                                       separators=(",", ":"), default=str)
    return row


# ---------------------------------------------------------------------------------------------------- OMPL
def ompl_seed(provenance: dict) -> int:
    """The seed of OMPL's random number generator for a cell: the scene's generator seed plus one (OMPL ignores a
    seed of 0), 1 for a scene without a seed (a file, a RotorPy world), so that a cell gives the same path on every
    run."""
    seed = provenance.get("seed", "")
    base = seed if isinstance(seed, int) and not isinstance(seed, bool) else 0
    return base % (2 ** 32 - 1) + 1


def run_ompl(scene: Scene, method: Method, seed: int = 1) -> dict[str, Any]:
    """OMPL planner with simplification; validity = exact clearance of the state, fine motion resolution.

    OMPL's random number generator is seeded with ``seed`` (recorded in the row's ``rng_seed``) before the planner
    is made, so the same cell samples the same states on every run (RRT* still refines for as long as its
    ``time_s`` lasts, so its path depends on how many iterations fit in that time)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)   # re-seeding a process that sampled before is logged as an error, yet it works
    ou.RNG.setSeed(int(seed))
    ou.setLogLevel(ou.LOG_WARN)   # OMPL logs every query on stderr; the row holds the outcome

    d = scene.dimension
    clearance = scene.clearance
    keeps = scene.geometry.point_test(clearance)
    low, high = scene.flight_bounds_min, scene.bounds_max
    t0 = time.perf_counter()
    space = ob.RealVectorStateSpace(d)
    bounds = ob.RealVectorBounds(d)
    for k in range(d):
        bounds.setLow(k, float(low[k]))
        bounds.setHigh(k, float(scene.bounds_max[k]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)

    def valid(state) -> bool:
        p = np.array([state[k] for k in range(d)])
        return keeps(p)

    ss.setStateValidityChecker(valid)
    extent = float(np.max(high - low))
    # motion checks every 2 cm, or a tenth of the clearance when that is finer
    ss.getSpaceInformation().setStateValidityCheckingResolution(min(0.02, max(clearance, 0.01) / 10) / extent)
    start, goal = space.allocState(), space.allocState()
    for k in range(d):     # a low start or goal: OMPL plans between the take-off and landing points, legs added after
        start[k], goal[k] = float(scene.takeoff_point[k]), float(scene.landing_point[k])
    ss.setStartAndGoalStates(start, goal)
    name = method.get("planner")
    planner = {"RRTConnect": og.RRTConnect, "RRTstar": og.RRTstar, "BITstar": og.BITstar}[name](
        ss.getSpaceInformation())
    ss.setPlanner(planner)
    ss.setup()
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    solved = ss.solve(float(method.get("time_s", 1.0)))
    exact = bool(solved) and ss.haveExactSolutionPath()
    if exact:
        ss.simplifySolution()
    solve = time.perf_counter() - t1
    row: dict[str, Any] = {"build_time_s": build, "solve_time_s": solve, "method_used": f"ompl-{name}",
                           "rng_seed": int(seed)}
    if not exact:
        row.update(status=f"no exact solution within {method.get('time_s', 1.0)} s ({solved})", success=False)
        if bool(solved):
            path = ss.getSolutionPath()
            row.update(_path_metrics(scene, np.array([[s[k] for k in range(d)] for s in path.getStates()])))
        return row
    states = ss.getSolutionPath().getStates()
    path = _with_legs(scene, np.array([[s[k] for k in range(d)] for s in states]))
    row.update(_path_metrics(scene, path))
    ok = _path_ok(scene, path)
    row.update(status="ok" if ok else f"simplified path breaks the clearance (exact min "
                                      f"{row['min_clearance_m']:.5f} m < {clearance} m)", success=ok)
    return row


def _with_legs(scene: Scene, path: np.ndarray) -> np.ndarray:
    """A path between the take-off and landing points with the vertical legs of a low start and goal added."""
    if scene.low_start:
        path = np.vstack([scene.start, path])
    if scene.low_goal:
        path = np.vstack([path, scene.goal])
    return path


# ---------------------------------------------------------------------------------------------------- trajectory peers
def _rotorpy_minsnap(points3: np.ndarray, times: np.ndarray | None):
    from rotorpy.trajectories.minsnap import MinSnap

    from optplan.trajectory import Trajectory

    ms = MinSnap(points=points3, v_max=3, v_avg=1, verbose=False)   # the library's documented defaults
    if getattr(ms, "null", False):
        raise RuntimeError("RotorPy MinSnap returned a single-point (null) trajectory")
    T = np.asarray(ms.delta_t, dtype=float)
    desc = np.asarray(ms.x_poly, dtype=float)            # (m, 3, deg+1), np.polyval order, local absolute time
    asc = desc[:, :, ::-1]
    scale = T[:, None, None] ** np.arange(asc.shape[2])[None, None, :]
    return Trajectory(T, asc * scale, source="rotorpy MinSnap")


def _minsnap_trajectories(points3: np.ndarray, times: np.ndarray):
    import minsnap_trajectories as mt

    from optplan.trajectory import Trajectory

    refs = [mt.Waypoint(time=float(t), position=p) for t, p in zip(times, points3, strict=True)]
    polys = mt.generate_trajectory(refs, degree=7, idx_minimized_orders=4, num_continuous_orders=4,
                                   algorithm="closed-form")
    T = np.asarray(polys.durations, dtype=float)
    c = np.transpose(np.asarray(polys.coefficients, dtype=float), (0, 2, 1))   # (m, dim, n_cfs)
    scale = T[:, None, None] ** np.arange(c.shape[2])[None, None, :]
    return Trajectory(T, c * scale, source="minsnap-trajectories")


def _run_trajectory_peer(scene: Scene, method: Method) -> dict[str, Any]:
    """Feed the waypoints optplan's reference pipeline handed to its own minimum snap to a peer generator."""
    from optplan.pipeline import plan

    res = plan(scene, _settings(method))
    ms = res.minsnap
    if ms is None or len(getattr(ms, "waypoints", [])) < 2:
        return {"status": f"no waypoints: optplan's pipeline ({method.get('reference')}) ended with "
                          f"{res.status.value}", "success": False, "build_time_s": 0.0, "solve_time_s": 0.0}
    wps = np.asarray(ms.waypoints, dtype=float)
    pts3 = scene.lift(wps[:, : scene.dimension])
    if ms.trajectory is not None and ms.trajectory.n_segments == len(wps) - 1:
        times = ms.trajectory.times                    # optplan's own time allocation
    else:
        times = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts3, axis=0), axis=1) / 1.0)])
    peer = method.get("peer")
    t0 = time.perf_counter()
    try:
        traj = _rotorpy_minsnap(pts3, None) if peer == "rotorpy-minsnap" else _minsnap_trajectories(pts3, times)
    except Exception as e:
        return {"status": f"peer failed: {type(e).__name__}: {e}", "success": False, "build_time_s": 0.0,
                "solve_time_s": time.perf_counter() - t0, **_path_metrics(scene, wps[:, : scene.dimension])}
    solve = time.perf_counter() - t0
    row: dict[str, Any] = {"build_time_s": 0.0, "solve_time_s": solve, "method_used": peer,
                           "minsnap_time_s": solve}
    row.update(_path_metrics(scene, wps[:, : scene.dimension]))
    row.update(_trajectory_metrics(scene, traj, res.vehicle))
    ok = row["feasible"]
    row.update(status="ok" if ok else f"infeasible: {row['violations']}", success=ok)
    return row


# ---------------------------------------------------------------------------------------------------- user methods
def _run_callable(scene: Scene, method: Method) -> dict[str, Any]:
    target = method.get("callable")
    module, _, name = target.partition(":")
    fn = getattr(importlib.import_module(module), name)
    options = {k: v for k, v in method.options if k != "callable"}
    out = dict(fn(scene, options))
    if "path" in out and not isinstance(out["path"], str):
        path = np.asarray(out.pop("path"), dtype=float)
        out.update(_path_metrics(scene, path))
        out.setdefault("success", _path_ok(scene, path))
    out.setdefault("status", "ok" if out.get("success") else
                   "failed: the path misses the goal, leaves the bounds or breaks the clearance")
    return out


_KINDS = {"optplan": _run_optplan, "ompl": run_ompl, "trajectory-peer": _run_trajectory_peer,
          "callable": _run_callable}


def run_cell(cell: Cell) -> dict[str, Any]:
    """Run one cell in this process and return its measured fields (no guard: see :func:`comparisons.runner`)."""
    scene = scene_from_dict(cell.scene, source=f"suite {cell.suite}: {cell.scene_name}")
    if cell.method.kind == "ompl":
        return run_ompl(scene, cell.method, ompl_seed(cell.provenance))
    return _KINDS[cell.method.kind](scene, cell.method)
