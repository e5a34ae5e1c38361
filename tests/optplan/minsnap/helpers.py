"""Checks shared by the minimum-snap tests: continuity jumps and an independent dense check of a trajectory."""

from __future__ import annotations

import numpy as np

import apf
import apf.judge
from optplan.minsnap.basis import basis
from optplan.minsnap.feasibility import flat_outputs


def jumps(tr, order):
    """Largest jump of the order-th time derivative at interior waypoints, from the two segments' own ends."""
    if tr.n_segments < 2:
        return 0.0
    b1, b0 = basis(1.0, tr.degree + 1, order)[0], basis(0.0, tr.degree + 1, order)[0]
    left = tr.coeffs[:-1] @ b1 / tr.durations[:-1, None] ** order
    right = tr.coeffs[1:] @ b0 / tr.durations[1:, None] ** order
    return float(np.abs(left - right).max())


def check_conditions(tr, w, continuity=4, boundary=3):
    """Waypoints, continuity up to ``continuity`` and rest up to ``boundary`` at both ends, to 1e-6."""
    np.testing.assert_allclose(tr.evaluate(tr.times), w, atol=1e-6)
    for r in range(1, continuity + 1):
        assert jumps(tr, r) < 1e-6 * max(1.0, np.abs(tr.evaluate(tr.times, r)).max())
    for r in range(1, boundary + 1):
        assert np.abs(tr.evaluate([0.0, tr.duration], r)).max() < 1e-6


def independent_check(scene, tr, vehicle):
    """Limits and clearance re-measured at 2 ms samples, without the stage's own report."""
    t = np.linspace(0, tr.duration, int(tr.duration / 0.002) + 2)
    x, v, a, j = (tr.evaluate(t, r) for r in range(4))
    d = scene.dimension
    assert scene.geometry.path_clearance(x[:, :d]) >= scene.clearance
    assert apf.judge.bounds_problem(scene, x[:, :d]) is None          # the bounds, the ground and the columns
    tol = 1 + 1e-6
    assert np.linalg.norm(v[:, :2], axis=1).max() <= vehicle.max_speed_xy * tol
    assert v[:, 2].max() <= vehicle.max_speed_up * tol and -v[:, 2].min() <= vehicle.max_speed_down * tol
    assert np.linalg.norm(a[:, :2], axis=1).max() <= vehicle.max_accel_xy * tol
    assert a[:, 2].max() <= vehicle.max_accel_up * tol and -a[:, 2].min() <= vehicle.max_accel_down * tol
    assert np.linalg.norm(j, axis=1).max() <= vehicle.max_jerk * tol
    f = flat_outputs(a, j, vehicle.hover_thrust)
    assert vehicle.min_thrust <= f["thrust"].min() and f["thrust"].max() <= vehicle.max_thrust
    assert f["tilt_deg"].max() <= vehicle.max_tilt_deg and f["body_rate_deg"].max() <= vehicle.max_body_rate_deg
    for r in range(5):
        assert jumps(tr, r) < 1e-6 * max(1.0, np.abs(tr.evaluate(tr.times, r)).max())
    for r in (1, 2, 3):
        assert np.abs(tr.evaluate([0.0, tr.duration], r)).max() < 1e-6
