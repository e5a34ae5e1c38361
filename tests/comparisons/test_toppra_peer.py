"""The time-optimal yardsticks of the minimum-snap table (comparisons/toppra_peer.py): TOPP-RA on a path, and the
jerk-limited optimum on a straight line."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from comparisons.toppra_peer import jerk_limited_line_duration, jerk_limited_line_position, toppra_duration
from optplan.vehicle import load_vehicle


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
    times = [jerk_limited_line_duration(x, v, a, 8.0) for x in (0.0, 0.5, 5.0, 20.0, 80.0)]
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    with pytest.raises(ValueError, match="positive bounds"):
        jerk_limited_line_duration(1.0, v, 0.0, 8.0)


def test_toppra_on_a_straight_line_is_the_trapezoid_of_its_axis_boxes():
    """Along x TOPP-RA holds a_x <= a_xy / sqrt(2) (the box in PX4's disc); on the diagonal the box's corner is the
    disc's whole a_xy, faster than any trajectory under the jerk bound too."""
    vehicle = load_vehicle("px4-default")
    L = 8.0
    along_x = toppra_duration(np.array([[0.0, 0.0, 2.0], [L, 0.0, 2.0]]), vehicle)
    s = L / math.sqrt(2)
    diagonal = toppra_duration(np.array([[0.0, 0.0, 2.0], [s, s, 2.0]]), vehicle)
    assert along_x == pytest.approx(2 * math.sqrt(L / (vehicle.max_accel_xy / math.sqrt(2))), rel=0.02)
    assert diagonal == pytest.approx(2 * math.sqrt(L / vehicle.max_accel_xy), rel=0.02)
    jerk = jerk_limited_line_duration(L, vehicle.max_speed_xy, vehicle.max_accel_xy, vehicle.max_jerk)
    assert jerk > 1.15 * diagonal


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
