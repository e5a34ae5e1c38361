"""The inequality rows of SnapQP, re-derived from their meaning on a trajectory (independent of the row builder)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from optplan.minsnap.qp import SnapQP, SnapShape, jerk_split
from optplan.trajectory import Trajectory
from optplan.vehicle import load_vehicle


def _expected_rows(tr, corridor, bounds, d, vehicle, shape):
    """Rows ``(value, limit)`` in SnapQP's documented order, measured on ``tr`` at each segment's samples."""
    S = tr.n_segments
    (bmin, bmax), samples, sides, jerk = bounds, shape.samples, shape.polygon_sides, shape.limit_jerk
    taus = np.arange(1, samples + 1) / samples
    P = np.polynomial.polynomial
    # each segment's own polynomial at its samples (tau = 1 is the segment's end, not the next one's start)
    p, v, a, j = (np.array([[[P.polyval(tau, P.polyder(tr.coeffs[i, ax], r)) / tr.durations[i] ** r
                              for ax in range(3)] for tau in taus] for i in range(S)]) for r in range(4))
    vals, lims = [], []

    def fam(x, lim):   # x: (S, samples), every segment and sample, segment-major
        vals.append(x.reshape(-1))
        lims.append(np.broadcast_to(lim, x.shape).reshape(-1))

    for i, (N, e) in enumerate(corridor):
        for r in range(N.shape[0]):
            vals.append(p[i, :, :d] @ N[r])
            lims.append(np.full(samples, e[r]))
    for ax in range(d):
        fam(p[:, :, ax], bmax[ax])
        fam(-p[:, :, ax], -bmin[ax])
    ang = 2 * np.pi * (np.arange(sides) + 0.5) / sides
    shrink = math.cos(math.pi / sides)
    for x, lxy, up, down in ((v, vehicle.max_speed_xy, vehicle.max_speed_up, vehicle.max_speed_down),
                             (a, vehicle.max_accel_xy, vehicle.max_accel_up, vehicle.max_accel_down)):
        for c, s in zip(np.cos(ang), np.sin(ang), strict=True):
            fam(c * x[:, :, 0] + s * x[:, :, 1], lxy * shrink)
        if d == 3:
            fam(x[:, :, 2], up)
            fam(-x[:, :, 2], down)
    if jerk:
        j_xy, j_z = jerk_split(vehicle.max_jerk, d)
        for c, s in zip(np.cos(ang), np.sin(ang), strict=True):
            fam(c * j[:, :, 0] + s * j[:, :, 1], j_xy * shrink)
        if d == 3:
            fam(j[:, :, 2], j_z)
            fam(-j[:, :, 2], j_z)
    return np.concatenate(vals), np.concatenate(lims)


@pytest.mark.parametrize("d, sides, jerk", [(3, 8, True), (3, 6, False), (2, 5, True)])
def test_rows_measure_what_they_bound(d, sides, jerk):
    rng = np.random.default_rng(d * 10 + sides)
    S, samples = 9, 4
    w = np.cumsum(rng.normal(size=(S + 1, 3)), axis=0) + 10.0
    T = rng.uniform(0.5, 2.5, S)
    corridor = [(rng.normal(size=(m, d)), rng.normal(size=m)) for m in rng.integers(0, 4, S)]
    corridor[2] = (np.zeros((0, d)), np.zeros(0))
    vehicle = load_vehicle("px4-default")
    bmin, bmax = np.array([0.5, -1.0, 0.2]), np.array([30.0, 25.0, 18.0])
    shape = SnapShape(samples=samples, polygon_sides=sides, limit_jerk=jerk)
    qp = SnapQP(w, T, corridor, (bmin, bmax), d, vehicle, shape)
    k = 1.7   # a uniform time scaling: only the right-hand sides change
    coeffs = rng.normal(size=(S, 3, 8))
    tr = Trajectory(T * k, coeffs)
    value, limit = _expected_rows(tr, corridor, (bmin, bmax), d, vehicle, shape)
    assert qp.n_rows == value.size
    # a row is ``T^r value <= T^r limit``, normalised: recover value and limit through the row's norm and order
    scale = (T * k)[qp.seg] ** qp._order / qp._rownorm
    np.testing.assert_allclose(qp.G @ coeffs.reshape(-1) / scale, value, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(qp.rhs(T * k) / scale, limit, rtol=1e-12, atol=1e-12)
    # unit rows (up to rounding), columns only in the row's own segment
    norms = np.sqrt(np.asarray(qp.G.multiply(qp.G).sum(axis=1)).ravel())
    np.testing.assert_allclose(norms, 1.0, rtol=1e-12)
    G = qp.G.tocoo()
    assert np.all(G.col // (3 * 8) == qp.seg[G.row])
