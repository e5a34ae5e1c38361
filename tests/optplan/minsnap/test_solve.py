"""minimum_snap on every shipped scene: limits and clearance at dense samples, solvers agree, the loop's fixes."""

from __future__ import annotations

import numpy as np
import pytest

import apf
from optplan.errors import InputError
from optplan.minsnap import MinsnapSettings, MinsnapStatus, available_qp_solvers, check_feasibility, minimum_snap
from optplan.minsnap.feasibility import flat_outputs
from optplan.vehicle import load_vehicle
from tests.optplan.minsnap.paths import scene_path
from tests.optplan.minsnap.test_basis import _jumps

FAST = MinsnapSettings(qp_solver="CLARABEL")


def _independent_check(scene, tr, vehicle):
    """Limits and clearance re-measured here at 2 ms samples, without the stage's own report."""
    t = np.linspace(0, tr.duration, int(tr.duration / 0.002) + 2)
    x, v, a, j = (tr.evaluate(t, r) for r in range(4))
    d = scene.dimension
    assert apf.path_min_clearance(x[:, :d], scene.lo, scene.hi) >= scene.clearance
    assert apf.inside_bounds(x[:, :d], scene.bounds_min, scene.bounds_max)
    tol = 1 + 1e-6
    assert np.linalg.norm(v[:, :2], axis=1).max() <= vehicle.max_speed_xy * tol
    assert v[:, 2].max() <= vehicle.max_speed_up * tol and -v[:, 2].min() <= vehicle.max_speed_down * tol
    assert np.linalg.norm(a[:, :2], axis=1).max() <= vehicle.max_accel_xy * tol
    assert a[:, 2].max() <= vehicle.max_accel_up * tol and -a[:, 2].min() <= vehicle.max_accel_down * tol
    assert np.linalg.norm(j, axis=1).max() <= vehicle.max_jerk * tol
    f = flat_outputs(a, j, vehicle.hover_thrust)
    assert vehicle.min_thrust <= f["thrust"].min() and f["thrust"].max() <= vehicle.max_thrust
    assert f["tilt_deg"].max() <= vehicle.max_tilt_deg and f["body_rate_deg"].max() <= vehicle.max_body_rate_deg
    # continuity and rest
    for r in range(5):
        assert _jumps(tr, r) < 1e-6 * max(1.0, np.abs(tr.evaluate(tr.times, r)).max())
    for r in (1, 2, 3):
        assert np.abs(tr.evaluate([0.0, tr.duration], r)).max() < 1e-6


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
    _independent_check(scene, res.trajectory, vehicle)


def test_osqp_and_clarabel_agree():
    scene = apf.load_scene("scenes/rotorpy-double-pillar.yaml")
    path = scene_path(scene.name)
    a = minimum_snap(scene, path, settings=MinsnapSettings(qp_solver="OSQP"))
    b = minimum_snap(scene, path, settings=MinsnapSettings(qp_solver="CLARABEL"))
    assert a.success and b.success
    np.testing.assert_allclose(a.trajectory.durations, b.trajectory.durations)
    t = np.linspace(0, a.trajectory.duration, 300)
    np.testing.assert_allclose(a.trajectory.evaluate(t), b.trajectory.evaluate(t), atol=1e-3)
    np.testing.assert_allclose(a.trajectory.evaluate(t, 1), b.trajectory.evaluate(t, 1), atol=1e-3)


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
    _independent_check(scene, res.trajectory, load_vehicle("intel-aero"))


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
