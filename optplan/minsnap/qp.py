"""The constrained minimum-snap QP in cvxpy: problem data as sparse matrices, right-hand sides as parameters.

The problem is built once per waypoint set (:class:`SnapQP`); right-hand sides (waypoints, corridor offsets,
limits times ``T_i^r``) are ``cp.Parameter``s, so re-solving after a uniform time scaling skips cvxpy's
canonicalisation.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from optplan.errors import InputError
from optplan.minsnap.basis import basis, cost_weights, equality_rhs, equality_rows, snap_gram, to_full_layout
from optplan.vehicle import VehicleProfile

__all__ = ["available_qp_solvers", "SnapQP"]

log = logging.getLogger(__name__)

_QP_CAPABLE = ("OSQP", "CLARABEL", "PIQP", "PROXQP", "DAQP", "QPALM", "HIGHS", "SCS", "CVXOPT", "ECOS", "GUROBI",
               "MOSEK", "CPLEX", "XPRESS", "COPT")


def available_qp_solvers() -> tuple[str, ...]:
    """Names of the installed cvxpy solvers that take this QP (OSQP first when present)."""
    installed = set(cp.installed_solvers())
    return tuple(s for s in _QP_CAPABLE if s in installed)


@dataclass
class _Rows:
    """Inequality rows ``sum_a w[a] * B_order(tau) c_(seg, a) <= rhs_unit * limit * T_seg^order (+ offset)``."""

    seg: list
    order: list
    tau: list
    w: list
    scale: list      # multiplies T_seg^order on the right-hand side
    offset: list     # added to the right-hand side (corridor and bounds, order 0)


def _polygon(m: int) -> np.ndarray:
    ang = 2 * np.pi * (np.arange(m) + 0.5) / m
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


class SnapQP:
    """Minimum-snap QP over fixed waypoints, with corridor, bounds and PX4-style limits at sampled times.

    Variables: the coefficients ``c`` of every segment and axis in normalised time (layout of
    :mod:`optplan.minsnap.basis`). Problem::

        minimise    sum_i w_i c_i^T Q c_i               w_i ∝ T_i^-7  (integral of squared snap)
        subject to  A c = b                            waypoints, continuity, rest at both ends
                    N_i p_i(tau_s) <= e_i               corridor half-spaces of segment i (exact geometry)
                    bounds_min <= p_i(tau_s) <= bounds_max
                    h_j . v_xy(tau_s) <= v_xy,max cos(pi/m)   m-gon inner approximation of |v_xy| <= v_xy,max
                    -v_down <= v_z(tau_s) <= v_up
                    same for acceleration (a_xy m-gon, -a_down <= a_z <= a_up)
                    |j_k(tau_s)| <= j_max / sqrt(3)     box inner approximation of |j| <= j_max

    at the samples ``tau_s`` of every segment, with ``p^(r) = B_r(tau) c / T_i^r``; each limit row is multiplied
    by ``T_i^r`` so only right-hand sides depend on the durations.
    """

    def __init__(self, waypoints: np.ndarray, durations: np.ndarray, corridor, bounds_min: np.ndarray,
                 bounds_max: np.ndarray, dimension: int, vehicle: VehicleProfile, *, degree: int, continuity: int,
                 boundary_order: int, samples: int, polygon_sides: int, limit_jerk: bool):
        t0 = time.perf_counter()
        self.n = n = degree + 1
        self.S = S = durations.size
        self.durations = np.asarray(durations, dtype=float)
        A1, m = equality_rows(self.durations, n, continuity, boundary_order)
        self.A = sp.vstack([to_full_layout(A1, S, n, a) for a in range(3)], format="csr")
        self.b = equality_rhs(waypoints, m).T.reshape(-1)
        w = np.repeat(cost_weights(self.durations), 3)
        self.P = sp.kron(sp.diags(w), sp.csr_matrix(snap_gram(n)), format="csc")
        self.P = (self.P + self.P.T) / 2
        taus = np.linspace(0.0, 1.0, samples + 1)[1:]
        rows = _Rows([], [], [], [], [], [])

        def add(seg, order, tau, wts, scale, offset):
            rows.seg.append(seg)
            rows.order.append(order)
            rows.tau.append(tau)
            rows.w.append(wts)
            rows.scale.append(scale)
            rows.offset.append(offset)

        segs = np.repeat(np.arange(S), samples)
        tt = np.tile(taus, S)
        k = segs.size
        eye = np.eye(3)
        # corridor
        for i, (N, e) in enumerate(corridor):
            for r_ in range(N.shape[0]):
                wv = np.zeros(3)
                wv[:dimension] = N[r_]
                add(np.full(samples, i), 0, taus, np.tile(wv, (samples, 1)), np.zeros(samples),
                    np.full(samples, e[r_]))
        # bounds (position)
        for a in range(dimension):
            add(segs, 0, tt, np.tile(eye[a], (k, 1)), np.zeros(k), np.full(k, bounds_max[a]))
            add(segs, 0, tt, np.tile(-eye[a], (k, 1)), np.zeros(k), np.full(k, -bounds_min[a]))
        poly = _polygon(polygon_sides)
        shrink = math.cos(math.pi / polygon_sides)
        for order, lim_xy, up, down in ((1, vehicle.max_speed_xy, vehicle.max_speed_up, vehicle.max_speed_down),
                                        (2, vehicle.max_accel_xy, vehicle.max_accel_up, vehicle.max_accel_down)):
            for h in poly:
                add(segs, order, tt, np.tile([h[0], h[1], 0.0], (k, 1)), np.full(k, lim_xy * shrink), np.zeros(k))
            if dimension == 3:
                add(segs, order, tt, np.tile(eye[2], (k, 1)), np.full(k, up), np.zeros(k))
                add(segs, order, tt, np.tile(-eye[2], (k, 1)), np.full(k, down), np.zeros(k))
        if limit_jerk:
            for a in range(dimension):
                for sgn in (1.0, -1.0):
                    add(segs, 3, tt, np.tile(sgn * eye[a], (k, 1)), np.full(k, vehicle.max_jerk / math.sqrt(3)),
                        np.zeros(k))
        seg = np.concatenate([np.broadcast_to(s_, np.shape(t_)) for s_, t_ in zip(rows.seg, rows.tau, strict=True)])
        order = np.concatenate([np.full(np.size(t_), o) for o, t_ in zip(rows.order, rows.tau, strict=True)])
        tau = np.concatenate(rows.tau)
        W = np.concatenate(rows.w)
        self._scale = np.concatenate(rows.scale)
        self._offset = np.concatenate(rows.offset)
        self._order = order
        self._seg = seg
        R = tau.size
        B = np.zeros((R, n))
        for o in np.unique(order):
            sel = order == o
            B[sel] = basis(tau[sel], n, int(o))
        norm = np.linalg.norm(B, axis=1) * np.linalg.norm(W, axis=1)
        self._rownorm = np.where(norm > 0, norm, 1.0)
        vals = (W[:, :, None] * B[:, None, :]) / self._rownorm[:, None, None]        # (R, 3, n)
        cols = (seg[:, None, None] * 3 + np.arange(3)[None, :, None]) * n + np.arange(n)[None, None, :]
        rr = np.broadcast_to(np.arange(R)[:, None, None], vals.shape)
        keep = vals != 0
        self.G = sp.csr_matrix((vals[keep], (rr[keep], cols[keep])), shape=(R, 3 * S * n))
        self.x = cp.Variable(3 * S * n)
        self.b_par = cp.Parameter(self.b.size)
        self.h_par = cp.Parameter(R)
        self.b_par.value = self.b
        self.h_par.value = self.rhs(self.durations)
        self.problem = cp.Problem(cp.Minimize(cp.quad_form(self.x, cp.psd_wrap(self.P))),
                                  [self.A @ self.x == self.b_par, self.G @ self.x <= self.h_par])
        self.n_rows = R
        self.build_time_s = time.perf_counter() - t0
        self._canonicalised: set[str] = set()

    def rhs(self, durations: np.ndarray) -> np.ndarray:
        """Inequality right-hand sides for segment durations ``durations`` (a uniform scaling of the built ones)."""
        ratio = np.asarray(durations, dtype=float) / self.durations
        if not np.allclose(ratio, ratio[0], rtol=1e-12):
            raise InputError("SnapQP.rhs", "durations", "non-uniform", "only a uniform time scaling keeps the "
                             "continuity rows; build a new SnapQP")
        T = np.asarray(durations, dtype=float)[self._seg]
        return (self._scale * T ** self._order + self._offset) / self._rownorm

    def canonicalise(self, solver: str) -> float:
        """Run cvxpy's canonicalisation for ``solver`` once (cached for later solves); returns the seconds spent."""
        if solver in self._canonicalised:
            return 0.0
        t0 = time.perf_counter()
        self.problem.get_problem_data(solver)
        self._canonicalised.add(solver)
        return time.perf_counter() - t0

    def solve(self, durations: np.ndarray, solver: str, options: dict) -> tuple[str, np.ndarray | None]:
        """Solve for uniformly scaled ``durations``; returns cvxpy's status and the coefficients (or None)."""
        self.h_par.value = self.rhs(durations)
        self.problem.solve(solver=solver, **options)
        x = self.x.value
        return self.problem.status, (None if x is None else np.asarray(x, dtype=float))
