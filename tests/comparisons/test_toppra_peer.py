"""The time-optimal yardsticks of the minimum-snap table (comparisons/toppra_peer.py): TOPP-RA on a path, and the
jerk-limited optimum on a straight line."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from comparisons.toppra_peer import (
    jerk_bound,
    jerk_limited_line_duration,
    jerk_limited_line_position,
    line_duration,
    toppra_duration,
    toppra_trajectory,
)
from optplan.vehicle import load_vehicle
from tests.common import seeded_boxes


def _reachable(length: float, T: float, v: float, a: float, j: float, n: int = 160) -> bool:
    """Whether some piecewise-constant jerk over ``n`` steps of ``T / n`` moves ``length`` from rest (zero
    acceleration) to rest within the bounds at the steps (a linear feasibility problem, independent of the formula)."""
    h = T / n
    # state after step k is linear in the jerks u_0..u_k: a_k = h sum u, v_k, x_k by exact integration
    rows_a, rows_v, rows_x = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    for k in range(n):
        i = np.arange(k + 1)
        left = (k - i) * h                   # time from the end of step i to the end of step k
        rows_a[k, i] = h
        rows_v[k, i] = h * left + h * h / 2
        rows_x[k, i] = h * left ** 2 / 2 + h * h * left / 2 + h ** 3 / 6
    A_eq = np.vstack([rows_x[-1], rows_v[-1], rows_a[-1]])
    A_ub = np.vstack([rows_v, -rows_v, rows_a, -rows_a])
    b_ub = np.concatenate([np.full(n, v), np.full(n, v), np.full(n, a), np.full(n, a)])
    res = linprog(np.zeros(n), A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=[length, 0.0, 0.0], bounds=[(-j, j)] * n,
                  method="highs")
    return bool(res.status == 0)


@pytest.mark.parametrize(("length", "v", "a", "j"), [
    (8.0, 12.0, 5.0, 8.0),       # px4-default: the acceleration bound reached, not the speed
    (40.0, 12.0, 5.0, 8.0),      # the speed reached: a cruise
    (0.3, 12.0, 5.0, 8.0),       # too short to reach either: jerk alone
    (15.0, 3.0, 2.5, 4.0),       # intel-aero: cruise
    (2.0, 3.0, 2.5, 40.0),       # stiff jerk: nearly the acceleration trapezoid
])
def test_the_jerk_limited_line_time_is_the_least_that_reaches(length, v, a, j):
    T = jerk_limited_line_duration(length, v, a, j)
    assert _reachable(length, 1.02 * T, v, a, j)
    assert not _reachable(length, 0.98 * T, v, a, j)


def test_the_jerk_limited_line_time_tends_to_the_trapezoid_and_grows_with_length():
    L, v, a = 10.0, 12.0, 5.0
    assert jerk_limited_line_duration(L, v, a, 1e6) == pytest.approx(2 * math.sqrt(L / a), rel=1e-3)
    for x in (L, 80.0):         # below and above the length at which the speed bound is reached (28.8 m)
        assert jerk_limited_line_duration(x, v, a, 1e6) == pytest.approx(line_duration(x, v, a), rel=1e-3)
    times = [jerk_limited_line_duration(x, v, a, 8.0) for x in (0.0, 0.5, 5.0, 20.0, 80.0)]
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    with pytest.raises(ValueError, match="positive bounds"):
        jerk_limited_line_duration(1.0, v, 0.0, 8.0)


@pytest.mark.parametrize("vehicle_name", ["px4-default", "intel-aero"])
@pytest.mark.parametrize("heading_deg", [0.0, 30.0, 45.0, 117.0])
@pytest.mark.parametrize("points", [2, 20])
def test_toppra_on_a_straight_line_is_the_trapezoid_of_the_disc_at_any_heading(vehicle_name, heading_deg, points):
    """The speed and acceleration discs, not boxes: the same time along an axis and on a diagonal, and however
    many points the line is drawn through (the spline's ends keep its speed)."""
    vehicle = load_vehicle(vehicle_name)
    L, V, A = 8.0, vehicle.max_speed_xy, vehicle.max_accel_xy
    u = np.array([math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg)), 0.0])
    line = np.array([0.0, 0.0, 2.0]) + np.linspace(0.0, L, points)[:, None] * u
    assert toppra_duration(line, vehicle) == pytest.approx(line_duration(L, V, A), rel=0.005)


def test_toppra_keeps_to_the_discs_and_reaches_them_on_curves():
    """On smooth curves of random shape the time-optimal trajectory's horizontal speed stays in its disc and its
    acceleration in the disc's polygon (up to the grid), and one of them is at its bound somewhere (else it could
    go faster)."""
    vehicle = load_vehicle("px4-default")
    rng = np.random.default_rng(11)
    for _ in range(4):
        t = np.linspace(0.0, 1.0, 80)
        bend, climb = rng.uniform(2.0, 8.0), rng.uniform(0.0, 2.0)
        curve = np.column_stack([12.0 * t, bend * np.sin(np.pi * t * rng.uniform(0.5, 2.0)),
                                 2.0 + climb * np.sin(np.pi * t)])
        traj = toppra_trajectory(curve, vehicle)
        ts = np.linspace(0.0, traj.duration, 8000)
        v, a = traj(ts, 1), traj(ts, 2)
        speed = np.hypot(v[:, 0], v[:, 1]) / vehicle.max_speed_xy
        accel = np.hypot(a[:, 0], a[:, 1]) / vehicle.max_accel_xy
        assert speed.max() <= 1.0 + 1e-6 and accel.max() <= 1.05
        assert max(speed.max(), accel.max()) >= 0.99
        assert np.all(v[:, 2] <= vehicle.max_speed_up + 1e-6) and np.all(-v[:, 2] <= vehicle.max_speed_down + 1e-6)


def test_no_plan_beats_the_peer_or_the_jerk_bound():
    """TOPP-RA on a plan's smoothed path and the jerk bound of its endpoints are lower bounds: every feasible
    trajectory takes at least as long (seeded scenes of boxes, both vehicles)."""
    from optplan import plan

    for name in ("px4-default", "intel-aero"):
        vehicle = load_vehicle(name)
        for seed in range(3):
            scene = seeded_boxes(seed)
            r = plan(scene, vehicle=vehicle)
            assert r.success, r.status
            duration = r.minsnap.trajectory.duration
            start, goal = scene.lift(np.array([scene.start, scene.goal]))
            assert duration >= 0.995 * toppra_duration(scene.lift(r.final_path), vehicle)
            assert duration >= jerk_bound(start, goal, vehicle)


def test_the_jerk_bound_is_the_line_optimum_of_the_horizontal_distance():
    vehicle = load_vehicle("px4-default")
    bounds = (vehicle.max_speed_xy, vehicle.max_accel_xy, vehicle.max_jerk)
    assert jerk_bound(np.array([0.0, 0.0, 1.0]), np.array([3.0, 4.0, 9.0]), vehicle) == pytest.approx(
        jerk_limited_line_duration(5.0, *bounds))
    assert jerk_bound(np.array([1.0, 1.0, 1.0]), np.array([1.0, 1.0, 9.0]), vehicle) == 0.0


@pytest.mark.parametrize(("length", "v", "a", "j"), [(8.0, 12.0, 5.0, 8.0), (40.0, 12.0, 5.0, 8.0),
                                                     (0.3, 12.0, 5.0, 8.0)])
def test_the_optimal_line_motion_moves_the_length_at_its_bounds(length, v, a, j):
    T = jerk_limited_line_duration(length, v, a, j)
    t = np.linspace(0.0, T, 4001)
    x = jerk_limited_line_position(t, length, v, a, j)
    speed = np.gradient(x, t)
    acc = np.gradient(speed, t)
    assert x[0] == 0.0 and x[-1] == pytest.approx(length, abs=1e-12)
    assert np.all(np.diff(x) >= -1e-12)
    assert speed.max() <= v * (1 + 1e-3) and np.abs(acc).max() <= a * (1 + 1e-2)


def test_no_minimum_snap_trajectory_beats_the_jerk_limited_optimum():
    """The table's floor of the polynomial family (bench_minsnap._snap_floor) keeps every limit, so it is never
    faster than the optimum it is drawn through."""
    from comparisons.bench_minsnap import _snap_floor

    vehicle = load_vehicle("px4-default")
    for length in (2.0, 8.0, 40.0):
        optimum = jerk_limited_line_duration(length, vehicle.max_speed_xy, vehicle.max_accel_xy, vehicle.max_jerk)
        assert optimum < _snap_floor(length, vehicle) < 1.3 * optimum
