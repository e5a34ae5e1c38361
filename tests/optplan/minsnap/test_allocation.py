"""The retimed time allocation (optplan/minsnap/allocation.py) and the reusable KKT solve it relies on."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import apf
from optplan.errors import InputError
from optplan.minsnap import MinsnapSettings, minimum_snap
from optplan.minsnap.allocation import Limits, _time_factors, profile_durations, retime, segment_time_factors
from optplan.minsnap.basis import SnapKKT, solve_unconstrained
from optplan.minsnap.qp import SnapShape
from optplan.vehicle import load_vehicle

VEHICLE = load_vehicle("px4-default")


def _walk(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(n - 1, 3)) * [3.0, 3.0, 0.5]
    steps += 0.3 * np.sign(steps)             # no two points closer than about 0.3 m
    return np.concatenate([[[0.0, 0.0, 5.0]], np.cumsum(steps, axis=0) + [0, 0, 5]])


def test_a_kkt_solved_again_at_other_durations_is_a_fresh_solve():
    w = _walk(1, 9)
    kkt = SnapKKT(w)
    kkt.solve(np.full(8, 0.7))
    T = np.linspace(0.4, 2.0, 8)
    np.testing.assert_allclose(kkt.solve(T).coeffs, SnapKKT(w).solve(T).coeffs, rtol=0, atol=1e-9)
    np.testing.assert_allclose(kkt.solve(T).evaluate(np.cumsum(T)[:-1]), w[1:-1], atol=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_many_kkt_solves_at_once_are_each_solve_bit_for_bit(seed):
    """The retiming's finite differences solve every perturbation in one block-diagonal factorisation: each block's
    coefficients are exactly those of its own solve (SuperLU pivots inside a block), so the allocation is unchanged."""
    rng = np.random.default_rng(seed)
    S = int(rng.integers(1, 20))
    kkt = SnapKKT(_walk(seed, S + 1))
    T = rng.uniform(0.2, 3.0, S)
    rows = np.vstack([T, T * np.exp(1e-3 * np.eye(S))])
    many = kkt.solve_many(rows)
    assert many.shape == (S + 1, S, 3, 8)
    for row, coeffs in zip(rows, many, strict=True):
        assert np.array_equal(coeffs, kkt.solve(row).coeffs)
    with pytest.raises(InputError, match="durations"):
        kkt.solve_many(np.vstack([T, -T]))


def test_time_factors_of_many_trajectories_are_each_trajectorys():
    w = _walk(3, 7)
    kkt, limits = SnapKKT(w), Limits.of(VEHICLE, 8, 3, 0.95)
    rows = np.vstack([np.full(6, 0.8), np.linspace(0.5, 2.0, 6)])
    C = kkt.solve_many(rows)
    both = _time_factors(C.reshape(-1, 3, 8), rows.reshape(-1), limits).reshape(2, 6)
    for row, k in zip(rows, both, strict=True):
        assert np.array_equal(k, segment_time_factors(kkt.solve(row), limits))


def test_profile_of_a_straight_line_is_the_rest_to_rest_trapezoid():
    """40 m along x at 0.5 of px4-default's limits (6 m/s, 2.5 m/s^2): 2.4 s up, 2.4 s down, 25.6 m cruise."""
    path = np.column_stack([np.linspace(0, 40, 401), np.zeros(401), np.full(401, 5.0)])
    T = profile_durations(path, np.array([0, 400]), VEHICLE, 0.5, 0.1)
    v, a = 6.0, 2.5
    assert T.sum() == pytest.approx(2 * v / a + (40 - v * v / a) / v, rel=2e-3)


def test_profile_slows_into_a_sharp_corner_and_not_on_a_straight():
    """Two 10 m legs: through a 90 degree corner the middle waypoint is passed slower than on a straight line."""
    straight = np.column_stack([np.linspace(0, 20, 201), np.zeros(201), np.full(201, 5.0)])
    corner = np.concatenate([np.column_stack([np.linspace(0, 10, 101), np.zeros(101), np.full(101, 5.0)]),
                             np.column_stack([np.full(100, 10.0), np.linspace(0.1, 10, 100), np.full(100, 5.0)])])
    t_straight = profile_durations(straight, np.array([0, 100, 200]), VEHICLE, 1.0, 0.1).sum()
    t_corner = profile_durations(corner, np.array([0, 100, 200]), VEHICLE, 1.0, 0.1).sum()
    assert t_corner > 1.2 * t_straight


def test_time_factors_follow_an_exact_time_scaling():
    traj = solve_unconstrained(_walk(2, 6), np.full(5, 1.5))
    limits = Limits.of(VEHICLE, 8, 3, 1.0)
    k = segment_time_factors(traj, limits)
    np.testing.assert_allclose(segment_time_factors(traj.time_scaled(2.0), limits), k / 2.0, rtol=1e-9)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 12), usage=st.floats(0.5, 1.0))
def test_retimed_durations_keep_the_sampled_limits_and_never_lose_time(seed, n, usage):
    w = _walk(seed, n)
    limits = Limits.of(VEHICLE, 8, 3, usage)
    T0 = np.maximum(np.linalg.norm(np.diff(w, axis=0), axis=1) / 3.0, 0.1)
    T, totals = retime(w, [T0], limits, SnapShape(), iterations=10, min_duration=0.1)
    k = segment_time_factors(solve_unconstrained(w, T), limits)
    assert k.max() <= 1 + 1e-9
    first = T0.sum() * segment_time_factors(solve_unconstrained(w, T0), limits).max()
    assert T.sum() <= first * (1 + 1e-9)
    assert all(b <= a * (1 + 1e-12) for a, b in zip(totals, totals[1:], strict=False))     # never longer (to rounding)


def test_retimed_trajectory_is_faster_and_passes_waypoints_moving():
    """paper-3d: the retimed allocation flies shorter than the trapezoid one, both feasible, and it does not stop
    at an interior waypoint (the trapezoid's allocation is rest-to-rest per segment, the QP then smooths)."""
    from optplan import plan

    scene = apf.load_scene("scenes/paper-3d.yaml")
    r = plan(scene, minsnap=None)
    fast = minimum_snap(scene, r.final_path, VEHICLE)
    slow = minimum_snap(scene, r.final_path, VEHICLE, MinsnapSettings(allocation="trapezoid"))
    assert fast.success and slow.success and fast.feasibility.feasible
    assert fast.trajectory.duration < 0.8 * slow.trajectory.duration
    t_inner = np.cumsum(fast.trajectory.durations)[:-1]
    speeds = np.linalg.norm(fast.trajectory.evaluate(t_inner, 1), axis=1)
    assert speeds.size and speeds.min() > 0.5
    assert max(fast.feasibility.ratios[k] for k in ("speed_xy", "accel_xy", "jerk")) <= 0.95 * 1.02
    assert math.isfinite(fast.extras["durations_scale"])
