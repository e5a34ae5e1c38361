"""minimum_snap on every shipped scene: limits and clearance at dense samples, solvers agree, the loop's fixes."""

from __future__ import annotations

import functools
import math
import re

import numpy as np
import pytest

import apf
from optplan.errors import InputError
from optplan.minsnap import (
    MinsnapSettings,
    MinsnapStatus,
    available_qp_solvers,
    check_feasibility,
    minimum_snap,
    solve_unconstrained,
)
from optplan.minsnap.backends import BackendSet, QPStatus
from optplan.minsnap.basis import rest_to_rest_peaks
from optplan.minsnap.qp import SnapQP, SnapShape
from optplan.minsnap.waypoints import allocate_times, select_waypoints, time_lower_bound_scale
from optplan.planners import plan_path
from optplan.smoother import smooth_path
from optplan.vehicle import load_vehicle
from tests.optplan.minsnap.helpers import independent_check
from tests.optplan.minsnap.paths import scene_path

FAST = MinsnapSettings()   # the default ACTIVE-SET solver


@pytest.mark.parametrize("vehicle_name", ["px4-default", "intel-aero"])
def test_shipped_scenes_keep_limits_and_clearance(shipped_scene_path, vehicle_name):
    scene = apf.load_scene(shipped_scene_path)
    path = scene_path(scene.name)
    assert scene.geometry.path_clearance(path) >= scene.clearance
    vehicle = load_vehicle(vehicle_name)
    res = minimum_snap(scene, path, vehicle, FAST)
    assert res.success, (res.status, res.extras["reasons"])
    assert res.status == "ok" and res.feasibility.feasible
    np.testing.assert_allclose(res.trajectory.evaluate(0.0)[0, :scene.dimension], scene.start, atol=1e-6)
    np.testing.assert_allclose(res.trajectory.evaluate(res.trajectory.duration)[0, :scene.dimension], scene.goal,
                               atol=1e-6)
    if scene.dimension == 2:
        assert np.all(res.trajectory.coeffs[:, 2, 0] == scene.altitude)
    assert res.build_time_s > 0 and res.solve_time_s > 0
    independent_check(scene, res.trajectory, vehicle)


@functools.cache
def _planned_path(scene_file):
    """The real planners and smoother on a shipped scene (cached: the smoother takes seconds on grid-forest)."""
    scene = apf.load_scene(scene_file)
    planned = plan_path(scene, "auto")
    assert planned.success, planned.status
    smoothed = smooth_path(scene, planned.path)
    return scene, (smoothed.path if smoothed.success else planned.path)


def test_planned_and_smoothed_paths_of_every_shipped_scene(shipped_scene_path):
    """The pipeline's own input: planners + smoother, then minimum snap with the default solver."""
    scene, path = _planned_path(str(shipped_scene_path))
    vehicle = load_vehicle(scene.vehicle, source=scene.source)
    res = minimum_snap(scene, path, vehicle)
    assert res.success, (res.status, res.extras["reasons"])
    assert res.feasibility.feasible and res.feasibility.min_clearance_m >= scene.clearance
    np.testing.assert_allclose(res.trajectory.evaluate(0.0)[0, :scene.dimension], scene.start, atol=1e-6)
    independent_check(scene, res.trajectory, vehicle)


@pytest.mark.parametrize("solver", ["ACTIVE-SET", "OSQP"])
def test_solvers_agree_with_clarabel(solver):
    scene = apf.load_scene("scenes/rotorpy-double-pillar.yaml")
    path = scene_path(scene.name)
    a = minimum_snap(scene, path, settings=MinsnapSettings(qp_solver=solver))
    b = minimum_snap(scene, path, settings=MinsnapSettings(qp_solver="CLARABEL"))
    assert a.success and b.success
    np.testing.assert_allclose(a.trajectory.durations, b.trajectory.durations)
    t = np.linspace(0, a.trajectory.duration, 300)
    np.testing.assert_allclose(a.trajectory.evaluate(t), b.trajectory.evaluate(t), atol=1e-3)
    np.testing.assert_allclose(a.trajectory.evaluate(t, 1), b.trajectory.evaluate(t, 1), atol=1e-3)


def _box_corridor_qp(S=12, seed=7, margin=0.3):
    """A QP whose corridor rows are active: a box ``margin`` around each segment of a random walk."""
    rng = np.random.default_rng(seed)
    w = np.cumsum(rng.normal(size=(S + 1, 3)) * 2.0, axis=0) + 20.0
    vehicle = load_vehicle("px4-default")
    T = allocate_times(w, vehicle, 0.6, 0.5, 0.1)
    corridor = [(np.vstack([np.eye(3), -np.eye(3)]),
                 np.concatenate([np.maximum(a, b) + margin, -(np.minimum(a, b) - margin)]))
                for a, b in zip(w[:-1], w[1:], strict=True)]
    return SnapQP(w, T, corridor, (np.zeros(3), np.full(3, 40.0)), 3, vehicle, SnapShape(limit_jerk=False)), w, T


def test_active_set_is_the_qp_optimum_with_active_rows():
    qp, w, T = _box_corridor_qp()
    solvers = BackendSet(qp)
    (st_c, xc), (st_a, xa), (st_o, xo) = ((s.status, s.x) for s in (solvers.solve(T, name)
                                                                     for name in ("CLARABEL", "ACTIVE-SET", "OSQP")))
    assert st_c is QPStatus.OPTIMAL and st_a is QPStatus.OPTIMAL and st_o.solved
    h = qp.rhs(T)
    # the active set really had work to do: the equality-only optimum breaks some rows
    direct = solve_unconstrained(w, T)
    assert (qp.G @ direct.coeffs.reshape(-1) - h).max() > 1e-3
    assert (qp.G @ xa - h).max() <= 1e-8 and np.abs(qp.A @ xa - qp.b).max() <= 1e-8

    def cost(x):
        return float(x @ (qp.P @ x))

    assert cost(xa) == pytest.approx(cost(xc), rel=1e-5)
    assert cost(xa) <= cost(xo) * (1 + 1e-5)
    np.testing.assert_allclose(xa, xc, atol=1e-3 * np.abs(xc).max())


def test_infeasible_allocation_is_scaled_before_the_qp():
    """Durations a tenth of the trapezoidal ones break the limits' lower bound: time is scaled first, cheaply."""
    scene = apf.load_scene("scenes/paper-3d.yaml")
    path = scene_path(scene.name)
    vehicle = load_vehicle("intel-aero")
    res = minimum_snap(scene, path, vehicle, MinsnapSettings(allocation="trapezoid", speed_fraction=10.0,
                                                              accel_fraction=50.0))
    reasons = res.extras["reasons"]
    assert res.success, reasons
    assert "lower bound on time" in reasons[0]
    # a necessary condition only: the QP may still need a time scaling, but no solver grinds on an allocation
    # the limits rule out: a handful of QP solves, not one per tenth of a scaling (counted, not timed)
    assert len(res.extras["qp_statuses"]) <= 6, res.extras["qp_statuses"]
    independent_check(scene, res.trajectory, vehicle)


def test_time_lower_bound_is_necessary():
    """A straight rest-to-rest segment flown at its exact limits needs at least the bound, and the bound is tight
    within the trapezoid's gap."""
    vehicle = load_vehicle("px4-default")
    w = np.array([[0.0, 0, 1], [30.0, 0, 1]])
    sv, sa, sj = rest_to_rest_peaks(7, 3)
    # the fastest degree-7 rest-to-rest profile inside speed, accel and jerk limits
    T_min = max(sv * 30 / vehicle.max_speed_xy, np.sqrt(sa * 30 / vehicle.max_accel_xy),
                np.cbrt(sj * 30 / vehicle.max_jerk))
    k = time_lower_bound_scale(w, np.array([T_min]), vehicle)
    assert k == 1.0
    k = time_lower_bound_scale(w, np.array([T_min / 3]), vehicle)
    assert 1.0 < k <= 3.0
    tr = solve_unconstrained(w, np.array([T_min / 3]))
    assert not check_feasibility(tr, apf.scene_from_dict(
        {"dimension": 3, "bounds": {"min": [-5, -5, 0], "max": [40, 5, 5]}, "start": [0, 0, 1], "goal": [30, 0, 1],
         "clearance": 0.1, "obstacles": []}), vehicle).feasible


def test_time_scaling_restores_feasibility_from_a_too_fast_allocation():
    scene = apf.load_scene("scenes/paper-2d.yaml")
    path = scene_path(scene.name)
    fast = MinsnapSettings(allocation="trapezoid", constrained=False, speed_fraction=4.0, accel_fraction=8.0,
                           qp_solver="CLARABEL")
    res = minimum_snap(scene, path, load_vehicle("intel-aero"), fast)
    reasons = res.extras["reasons"]
    assert any("time x" in r for r in reasons), reasons
    assert res.success and res.feasibility.feasible
    # the first allocation really was too fast: the same waypoints without scaling break the limits
    from optplan.minsnap import solve_unconstrained
    from optplan.minsnap.waypoints import allocate_times
    w3 = np.column_stack([res.waypoints, np.full(len(res.waypoints), scene.altitude)])
    T0 = allocate_times(w3, load_vehicle("intel-aero"), 4.0, 8.0, 0.1)
    first = check_feasibility(solve_unconstrained(w3, T0), scene, load_vehicle("intel-aero"))
    assert not first.feasible
    k = res.trajectory.duration / first.duration_s
    assert k > 1
    independent_check(scene, res.trajectory, load_vehicle("intel-aero"))


def test_colliding_path_gives_a_status_not_a_trajectory():
    scene = apf.load_scene("scenes/paper-2d.yaml")
    res = minimum_snap(scene, np.array([scene.start, scene.goal]), settings=FAST)
    assert not res.success and res.status is MinsnapStatus.PATH_COLLIDES and res.trajectory is None
    assert res.status.value.startswith("infeasible:")


def test_bad_input():
    scene = apf.load_scene("scenes/paper-2d.yaml")
    path = scene_path(scene.name)
    for bad, key in (({"qp_solver": "NOPE"}, "qp_solver"), ({"degree": 3}, "degree"),
                     ({"samples_per_segment": 0}, "samples_per_segment"), ({"limit_usage": 1.5}, "limit_usage"),
                     ({"time_margin": float("nan")}, "time_margin"), ({"allocation": "fast"}, "allocation"),
                     ({"solver_options": {"max_iter": 1}}, "solver_options"), ({"limit_jerk": "yes"}, "limit_jerk")):
        with pytest.raises(InputError, match=key):      # at construction, before any solve
            MinsnapSettings(**bad)
    with pytest.raises(InputError, match="path"):
        minimum_snap(scene, np.c_[path, path[:, :1]], settings=FAST)
    assert {"OSQP", "CLARABEL"} <= set(available_qp_solvers())


TRAP_3D_PATH = np.array([[6.5, 5, 1.5], [-3.7, 6.9, 1.5], [-2.9, 8.3, 1.5], [8.9, 7.9, 1.5], [12, 5, 1.5]])
"""The grid search's path through trap-3d (what ``plan(..., smoother=None)`` hands to minimum snap)."""


def test_leaving_the_bounds_inserts_a_waypoint_where_the_bounds_are_left():
    """trap-3d unsmoothed (the grid search's path of an earlier planner): the first solve keeps the clearance but
    overshoots y = 10 in segment 2, while its closest approach to a box is in segment 0; the waypoint goes into
    segment 2 and minimum snap succeeds."""
    scene = apf.load_scene("scenes/trap-3d.yaml")
    first = minimum_snap(scene, TRAP_3D_PATH, settings=MinsnapSettings(max_iterations=1, allocation="trapezoid"))
    rep = first.feasibility
    assert first.status is MinsnapStatus.OUT_OF_BOUNDS and first.status.value.startswith("infeasible:")
    assert rep.min_clearance_m >= scene.clearance and not rep.inside_bounds
    assert first.trajectory.segment_at(rep.bounds_exit_t_s) == 2
    assert first.trajectory.segment_at(rep.min_clearance_t_s) == 0
    # independently: the first 1 ms sample outside the bounds lies in segment 2, at the reported time
    t = np.arange(0.0, first.trajectory.duration, 1e-3)
    x = first.trajectory.evaluate(t)
    out = np.nonzero(np.any((x > scene.bounds_max + 1e-6) | (x < scene.bounds_min - 1e-6), axis=1))[0]
    assert out.size and abs(t[out[0]] - rep.bounds_exit_t_s) <= MinsnapSettings().check_dt_s
    assert first.trajectory.segment_at(t[out[0]]) == 2
    assert len(first.waypoints) == len(select_waypoints(TRAP_3D_PATH, scene, 0.25))
    assert "no iteration left" in first.extras["reasons"][-1]

    res = minimum_snap(scene, TRAP_3D_PATH, settings=MinsnapSettings(allocation="trapezoid"))
    assert res.success, res.extras["reasons"]
    first_fix = res.extras["reasons"][0]
    assert first_fix.startswith("leaves the workspace bounds") and "segment 2" in first_fix
    independent_check(scene, res.trajectory, load_vehicle(scene.vehicle))


def test_direct_osqp_gets_the_user_options():
    qp, w, T = _box_corridor_qp()
    solvers = BackendSet(qp)
    limited = solvers.solve(T, "OSQP", {"max_iter": 1})
    assert limited.status is QPStatus.STOPPED and limited.x is None
    assert limited.detail == "maximum iterations reached" and limited.iterations == 1
    assert solvers.solve(T, "OSQP").status.solved
    scene = apf.load_scene("scenes/rotorpy-double-pillar.yaml")
    res = minimum_snap(scene, scene_path(scene.name),
                       settings=MinsnapSettings(qp_solver="OSQP", solver_options=(("max_iter", 1),)))
    assert res.extras["qp_statuses"][0] == "stopped (maximum iterations reached)"
    assert res.success and "fell back to CLARABEL" in res.extras["reasons"][0]


@pytest.mark.parametrize("solver, options", [("ACTIVE-SET", (("max_iter", 1),)), ("OSQP", (("max_iter", 50),))])
def test_a_solver_limit_falls_back_instead_of_slowing_down(solver, options):
    """A solver stopped by its iteration limit says nothing about feasibility: the same durations as CLARABEL."""
    for name in ("paper-3d-blocked", "rotorpy-grid-forest"):
        scene = apf.load_scene(f"scenes/{name}.yaml")
        path = scene_path(name)
        limited = minimum_snap(scene, path, settings=MinsnapSettings(qp_solver=solver, solver_options=options,
                                                                     allocation="trapezoid"))
        ref = minimum_snap(scene, path, settings=MinsnapSettings(qp_solver="CLARABEL", allocation="trapezoid"))
        assert limited.success and ref.success
        assert any("fell back to CLARABEL" in r for r in limited.extras["reasons"])
        assert "CLARABEL" in limited.extras["solvers_used"]
        np.testing.assert_allclose(limited.trajectory.durations, ref.trajectory.durations, rtol=1e-9)
        assert limited.extras["durations_scale"] == pytest.approx(ref.extras["durations_scale"])


def test_stop_and_go_durations_are_computed_only_when_used(monkeypatch):
    """grid-forest's first QP at a full-acceleration trapezoid is infeasible early in the loop: a plain x1.5, no
    stop-and-go computation."""
    import optplan.minsnap.solve as solve_mod

    calls = []
    real = solve_mod.stop_and_go_durations
    monkeypatch.setattr(solve_mod, "stop_and_go_durations", lambda *a: calls.append(1) or real(*a))
    scene = apf.load_scene("scenes/rotorpy-grid-forest.yaml")
    res = minimum_snap(scene, scene_path(scene.name),
                       settings=MinsnapSettings(qp_solver="CLARABEL", allocation="trapezoid", accel_fraction=1.0))
    assert res.success and "QP infeasible: time x1.50" in res.extras["reasons"]
    assert calls == []
    # near the end of the loop it is used
    res = minimum_snap(scene, scene_path(scene.name), settings=MinsnapSettings(
        qp_solver="CLARABEL", allocation="trapezoid", accel_fraction=1.0, max_iterations=3))
    assert calls and res.extras["qp_statuses"][0] == "infeasible"


def test_a_waypoint_insertion_keeps_the_slow_down_found_before():
    """Too fast an allocation is scaled (lower bound, then an infeasible QP) before the bounds force a waypoint:
    the durations for the new waypoints carry the same factor instead of starting again from the allocation."""
    scene = apf.load_scene("scenes/trap-3d.yaml")
    vehicle = load_vehicle("intel-aero")
    s = MinsnapSettings(allocation="trapezoid", speed_fraction=10.0, accel_fraction=50.0)
    res = minimum_snap(scene, TRAP_3D_PATH, vehicle, s)
    reasons = res.extras["reasons"]
    assert res.success, reasons
    first_insert = next(i for i, r in enumerate(reasons) if "inserted" in r)
    factors = [float(m) for r in reasons[:first_insert] for m in re.findall(r"time x([0-9.]+)", r)]
    assert len(factors) >= 2                            # the lower bound and the infeasible QP
    T0 = allocate_times(res.waypoints, vehicle, s.speed_fraction, s.accel_fraction, s.min_segment_s)
    ratio = res.trajectory.durations / T0
    np.testing.assert_allclose(ratio, res.extras["durations_scale"], rtol=1e-9)
    assert res.extras["durations_scale"] == pytest.approx(math.prod(factors), rel=2e-3)
    independent_check(scene, res.trajectory, vehicle)


def test_backend_failures_are_a_status_not_an_exception(monkeypatch):
    import cvxpy as cp

    import optplan.minsnap.solve as solve_mod
    from optplan.errors import SolverError

    scene = apf.load_scene("scenes/paper-2d.yaml")
    path = scene_path(scene.name)

    def singular(*_a, **_k):
        raise SolverError("the minimum-snap KKT system is singular (factor is exactly singular)")

    monkeypatch.setattr(solve_mod, "solve_unconstrained", singular)
    res = minimum_snap(scene, path, settings=MinsnapSettings(constrained=False))
    assert res.status is MinsnapStatus.QP_FAILED and not res.success
    assert "singular" in res.extras["reasons"][-1]

    def broken(*_a, **_k):
        raise SolverError("cvxpy CLARABEL: Solver 'CLARABEL' failed.")

    monkeypatch.setattr(BackendSet, "solve", broken)
    res = minimum_snap(scene, path, settings=MinsnapSettings(qp_solver="CLARABEL"))
    assert res.status is MinsnapStatus.QP_FAILED
    assert "every solver stopped short" in res.extras["reasons"][-1] and "ACTIVE-SET" in res.extras["reasons"][-1]
    monkeypatch.undo()

    def cvxpy_fails(*_a, **_k):        # cvxpy's own error, inside its backend: a SolverError, then the next solver
        raise cp.error.SolverError("Solver 'CLARABEL' failed.")

    monkeypatch.setattr(cp.Problem, "solve", cvxpy_fails)
    res = minimum_snap(scene, path, settings=MinsnapSettings(qp_solver="CLARABEL"))
    assert res.success and "ACTIVE-SET" in res.extras["solvers_used"]
    assert "CLARABEL" in " ".join(res.extras["reasons"])
    monkeypatch.undo()

    def bad_projection(*_a, **_k):
        raise SolverError("projection onto the continuity constraints failed")

    monkeypatch.setattr(solve_mod, "project_onto_equalities", bad_projection)
    res = minimum_snap(scene, path, settings=FAST)
    assert res.status is MinsnapStatus.QP_FAILED and "projection" in res.extras["reasons"][-1]


def test_projection_on_dependent_rows_raises_solver_error():
    """A numerically singular ``A A^T`` (a repeated row) is a SolverError, not NaN coefficients."""
    import scipy.sparse as sp

    from optplan.errors import SolverError
    from optplan.minsnap.basis import project_onto_equalities

    A = sp.csr_matrix(np.array([[1.0, 2.0, 0.0], [1.0, 2.0, 0.0]]))
    with pytest.raises(SolverError):
        project_onto_equalities(np.zeros(3), A, np.array([1.0, 2.0]))


MAZE_PATH = [[1.0, 1.0], [1.84, 1.404], [2.008, 1.485], [2.176, 1.565], [2.344, 1.646], [2.438, 1.909],
             [2.488, 2.151], [2.539, 2.392], [2.59, 2.634], [3.445, 5.684], [3.496, 5.926], [3.547, 6.167],
             [3.641, 6.431], [3.887, 6.477], [4.133, 6.524], [4.379, 6.571], [7.0, 7.0]]
"""A taut path through the standard suite's maze-2d-s2 (the planner's, at the commit that added the second start):
round its corners the QP at the retimed allocation is infeasible."""


def test_a_slow_down_for_an_infeasible_qp_gets_a_second_start():
    """The QP at the retimed allocation is infeasible, time is scaled, and the second start with chords of at most
    RETRY_CHORD_M is kept only when it is feasible and faster (here it is: more pieces give the corridor and the
    jerk limit room)."""
    from comparisons.suite import load_suite
    from optplan.minsnap.solve import RETRY_CHORD_M

    suite = load_suite("comparisons/suites/standard.yaml")
    scene = next(apf.scene_from_dict(d, source=n) for n, d, _ in suite.scenes if n == "maze-2d-s2")
    r = minimum_snap(scene, np.array(MAZE_PATH))
    reasons = r.extras["reasons"]
    first = [x for x in reasons if x.startswith("QP infeasible: time x")]
    note = next(x for x in reasons if x.startswith("second start"))
    assert first and reasons.index(first[0]) < reasons.index(note), reasons
    found = re.fullmatch(rf"second start \(chords of at most {RETRY_CHORD_M:g} m, \d+ segments\): ok, "
                         r"([\d.]+) s; kept \(first start: ok, ([\d.]+) s\)", note)
    assert found, note
    assert r.success and r.feasibility.feasible
    assert float(found[1]) == round(r.trajectory.duration, 2) < float(found[2])
    assert r.extras["segments"] == len(r.waypoints) - 1
