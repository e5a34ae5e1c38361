"""minimum_snap on every shipped scene: limits and clearance at dense samples, solvers agree, the loop's fixes."""

from __future__ import annotations

import functools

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
from optplan.minsnap.basis import rest_to_rest_peaks
from optplan.minsnap.qp import SnapQP
from optplan.minsnap.waypoints import allocate_times, time_lower_bound_scale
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
    assert apf.path_min_clearance(path, scene.lo, scene.hi) >= scene.clearance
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
    return SnapQP(w, T, corridor, np.zeros(3), np.full(3, 40.0), 3, vehicle, degree=7, continuity=4,
                  boundary_order=3, samples=6, polygon_sides=8, limit_jerk=False), w, T


def test_active_set_is_the_qp_optimum_with_active_rows():
    qp, w, T = _box_corridor_qp()
    st_c, xc = qp.solve(T, "CLARABEL", {})
    st_a, xa = qp.solve(T, "ACTIVE-SET", {}, fallback=False)
    st_o, xo = qp.solve(T, "OSQP", {})
    assert st_c == "optimal" and st_a == "optimal" and st_o in ("optimal", "optimal_inaccurate")
    assert qp.last_info["solver"] == "OSQP"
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
    res = minimum_snap(scene, path, vehicle, MinsnapSettings(speed_fraction=10.0, accel_fraction=50.0))
    reasons = res.extras["reasons"]
    assert res.success, reasons
    assert "lower bound on time" in reasons[0]
    # a necessary condition only: the QP may still need a time scaling, but no solver grinds on an allocation
    # the limits rule out, and a rejected allocation costs little
    assert res.solve_time_s < 0.2, (res.solve_time_s, res.extras["qp_statuses"])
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
    fast = MinsnapSettings(constrained=False, speed_fraction=4.0, accel_fraction=8.0, qp_solver="CLARABEL")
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
    with pytest.raises(InputError, match="qp_solver"):
        minimum_snap(scene, path, settings=MinsnapSettings(qp_solver="NOPE"))
    with pytest.raises(InputError, match="degree"):
        minimum_snap(scene, path, settings=MinsnapSettings(degree=3))
    with pytest.raises(InputError, match="samples_per_segment"):
        minimum_snap(scene, path, settings=MinsnapSettings(samples_per_segment=0))
    with pytest.raises(InputError, match="path"):
        minimum_snap(scene, np.c_[path, path[:, :1]], settings=FAST)
    assert {"OSQP", "CLARABEL"} <= set(available_qp_solvers())
