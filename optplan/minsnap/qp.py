"""The constrained minimum-snap QP as data: sparse matrices built once per waypoint set.

Only the inequality right-hand sides (corridor offsets, limits times ``T_i^r``) depend on a uniform time scaling,
so a re-solve changes ``h`` alone. The solvers are backends, one module each: ``optplan/minsnap/backends/``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from optplan.errors import InputError
from optplan.minsnap.basis import (
    basis,
    cost_weights,
    equality_rhs,
    equality_rows,
    free_knot_rows,
    snap_gram,
    to_full_layout,
)
from optplan.vehicle import VehicleProfile

__all__ = ["SnapQP", "SnapShape", "jerk_split"]


@dataclass(frozen=True)
class SnapShape:
    """What the QP is made of (the fields of the same name in ``optplan/minsnap/settings.py``)."""

    degree: int = 7
    """Polynomial degree per segment and axis."""
    continuity: int = 4
    """Highest derivative continuous at interior waypoints."""
    boundary_order: int = 3
    """Highest derivative held at zero at start and goal."""
    samples: int = 6
    """Sampled times per segment at which the inequalities hold."""
    polygon_sides: int = 8
    """Sides of the inner polygon of the horizontal speed, acceleration and jerk discs."""
    limit_jerk: bool = True
    """Whether jerk is bounded."""


JERK_XY_SHARE = 0.9
"""Share of the jerk limit given to the horizontal jerk polygon of a 3-D scene (the vertical part gets the rest of
the ball: ``sqrt(1 - 0.9^2) = 0.44`` of it); a 2-D scene's polygon gets the whole limit."""


def jerk_split(max_jerk: float, dimension: int) -> tuple[float, float]:
    """Horizontal and vertical jerk bounds ``(J_xy, J_z)`` of the QP with ``J_xy^2 + J_z^2 = max_jerk^2``: a
    horizontal polygon inside the disc of radius ``J_xy`` and ``|j_z| <= J_z`` keep ``|j| <= max_jerk``."""
    if dimension == 2:
        return float(max_jerk), 0.0
    return JERK_XY_SHARE * max_jerk, math.sqrt(1.0 - JERK_XY_SHARE ** 2) * max_jerk


_Corridor = Sequence[tuple[np.ndarray, np.ndarray]]
"""Per segment, the half-spaces ``N p <= e`` of the corridor: ``(N, e)`` with ``N`` of shape ``(m_i, dimension)``."""
_Rows = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, np.ndarray, np.ndarray]
"""What :func:`_inequality_rows` returns: ``seg, order, tau_idx, W, scale, offset, n_corridor, f_order, f_w``."""


def _polygon(m: int) -> np.ndarray:
    ang = 2 * np.pi * (np.arange(m) + 0.5) / m
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _inequality_rows(S: int, taus: np.ndarray, corridor: _Corridor, bounds: tuple[np.ndarray, np.ndarray],
                     dimension: int, vehicle: VehicleProfile, shape: SnapShape) -> _Rows:
    """The inequality rows of :class:`SnapQP`, built family by family with array operations.

    Row ``r`` reads ``W[r] . B_order[r](taus[tau_idx[r]]) c_seg[r] <= scale[r] T_seg[r]^order[r] + offset[r]``
    (before normalisation). Order of the rows: corridor (per segment, per half-space, per sample), position
    bounds (per axis: upper, lower), then for velocity and acceleration the polygon sides and the vertical
    limits (up, down; 3-D only), then the jerk box (per axis: +, -); a limit family holds every segment and
    sample, segment-major.

    Parameters
    ----------
    S : int
        Number of segments.
    taus : array, shape (samples,)
        Normalised sample times in ``(0, 1]``.
    corridor : sequence of (N, e)
        Per segment, half-spaces ``N p <= e`` with ``N`` of shape ``(m_i, dimension)``.
    bounds : (array, array)
        Position bounds, lower and upper (first ``dimension`` entries used).
    dimension : int
        2 or 3.
    vehicle : VehicleProfile
    shape : SnapShape
        Its ``polygon_sides`` and ``limit_jerk`` are used here.

    Returns
    -------
    seg, order, tau_idx : int arrays, shape (R,)
    W : array, shape (R, 3)
        Axis weights.
    scale, offset : arrays, shape (R,)
    n_corridor : int
        Number of corridor rows (the first ones).
    f_order : int array, shape (F,)
        Derivative order of each limit family.
    f_w : array, shape (F, 3)
        Axis weights of each limit family.
    """
    ns = taus.size
    (bounds_min, bounds_max), polygon_sides, limit_jerk = bounds, shape.polygon_sides, shape.limit_jerk
    # corridor: every half-space of segment i at every sample of segment i
    counts = np.array([np.shape(e)[0] for _, e in corridor], dtype=int)
    if counts.sum():
        Nc = np.zeros((int(counts.sum()), 3))
        Nc[:, :dimension] = np.concatenate([np.asarray(N, dtype=float).reshape(-1, dimension) for N, _ in corridor])
        ec = np.concatenate([np.asarray(e, dtype=float).reshape(-1) for _, e in corridor])
    else:
        Nc, ec = np.zeros((0, 3)), np.zeros(0)
    cseg = np.repeat(np.arange(counts.size), counts)
    c_seg = np.repeat(cseg, ns)
    c_tau = np.tile(np.arange(ns), cseg.size)
    # limit families: (order, axis weights, right-hand side scale, offset), each over every segment and sample
    eye = np.eye(3)
    fam: list[tuple[int, np.ndarray, float, float]] = []
    for a in range(dimension):
        fam += [(0, eye[a], 0.0, float(bounds_max[a])), (0, -eye[a], 0.0, -float(bounds_min[a]))]
    poly = _polygon(polygon_sides)
    shrink = math.cos(math.pi / polygon_sides)
    for o, lim_xy, up, down in ((1, vehicle.max_speed_xy, vehicle.max_speed_up, vehicle.max_speed_down),
                                (2, vehicle.max_accel_xy, vehicle.max_accel_up, vehicle.max_accel_down)):
        fam += [(o, np.array([h[0], h[1], 0.0]), lim_xy * shrink, 0.0) for h in poly]
        if dimension == 3:
            fam += [(o, eye[2], up, 0.0), (o, -eye[2], down, 0.0)]
    if limit_jerk:
        j_xy, j_z = jerk_split(vehicle.max_jerk, dimension)
        fam += [(3, np.array([h[0], h[1], 0.0]), j_xy * shrink, 0.0) for h in poly]
        if dimension == 3:
            fam += [(3, sgn * eye[2], j_z, 0.0) for sgn in (1.0, -1.0)]
    F, k = len(fam), S * ns
    f_order = np.array([f[0] for f in fam], dtype=int)
    f_w = np.array([f[1] for f in fam], dtype=float).reshape(F, 3)
    f_scale = np.array([f[2] for f in fam], dtype=float)
    f_offset = np.array([f[3] for f in fam], dtype=float)
    seg = np.concatenate([c_seg, np.tile(np.repeat(np.arange(S), ns), F)])
    tau_idx = np.concatenate([c_tau, np.tile(np.arange(ns), S * F)])
    order = np.concatenate([np.zeros(c_seg.size, dtype=int), np.repeat(f_order, k)])
    W = np.concatenate([np.repeat(Nc, ns, axis=0), np.repeat(f_w, k, axis=0)])
    scale = np.concatenate([np.zeros(c_seg.size), np.repeat(f_scale, k)])
    offset = np.concatenate([np.repeat(ec, ns), np.repeat(f_offset, k)])
    return seg, order, tau_idx, W, scale, offset, c_seg.size, f_order, f_w


def _normalised_entries(order: np.ndarray, tau_idx: np.ndarray, W: np.ndarray, Bu: np.ndarray,
                        n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Entries of inequality rows within their segment's block, normalised to unit row norm.

    Parameters
    ----------
    order, tau_idx : int arrays, shape (r,)
    W : array, shape (r, 3)
    Bu : array, shape (orders, samples, n)
        Basis rows per order and sample.
    n : int
        Coefficients per axis.

    Returns
    -------
    data : array
        Nonzero entries, row by row, ascending column.
    cols : int array
        Their columns within the segment's block (``axis * n + power``).
    lengths : int array, shape (r,)
        Nonzero entries per row.
    rownorm : array, shape (r,)
        The norm each row was divided by (1 for an all-zero row).
    """
    B = Bu[order, tau_idx]                                                          # (r, n)
    norm = np.linalg.norm(Bu, axis=2)[order, tau_idx] * np.linalg.norm(W, axis=1)
    rownorm = np.where(norm > 0, norm, 1.0)
    vals = (W[:, :, None] * B[:, None, :]) / rownorm[:, None, None]                 # (r, 3, n)
    keep = vals != 0
    cols = np.broadcast_to(np.arange(3)[:, None] * n + np.arange(n)[None, :], vals.shape)
    return vals[keep], cols[keep], keep.sum(axis=(1, 2)), rownorm


def _inequality_matrix(S: int, n: int, taus: np.ndarray, rows: _Rows) -> tuple[sp.csr_matrix, np.ndarray]:
    """The normalised inequality matrix ``G`` (CSR) of the rows of :func:`_inequality_rows`, and the row norms.

    A limit family's rows repeat one pattern per segment (the same axis weights, order and samples), shifted by
    the segment's block of columns: the entries are computed once per family and sample and tiled over the
    segments; corridor rows are computed one by one.
    """
    seg, order, tau_idx, W, _scale, _offset, nc, f_order, f_w = rows
    ns, F = taus.size, f_order.size
    block = 3 * n
    Bu = np.stack([basis(taus, n, o) for o in range(int(order.max()) + 1 if order.size else 1)])
    data_c, cols_c, len_c, rn_c = _normalised_entries(order[:nc], tau_idx[:nc], W[:nc], Bu, n)
    cols_c = cols_c + np.repeat(seg[:nc] * block, len_c)
    # one prototype row per (family, sample), in segment 0
    data_p, cols_p, len_p, rn_p = _normalised_entries(np.repeat(f_order, ns), np.tile(np.arange(ns), F),
                                                      np.repeat(f_w, ns, axis=0), Bu, n)
    per_family = len_p.reshape(F, ns).sum(axis=1)
    bounds = np.concatenate([[0], np.cumsum(per_family)])
    data, cols = [data_c], [cols_c]
    shift = np.arange(S) * block
    for f in range(F):
        lo, hi = bounds[f], bounds[f + 1]
        data.append(np.tile(data_p[lo:hi], S))
        cols.append((shift[:, None] + cols_p[None, lo:hi]).reshape(-1))
    lengths = np.concatenate([len_c, np.tile(len_p.reshape(F, ns), (1, S)).reshape(-1)])
    rownorm = np.concatenate([rn_c, np.tile(rn_p.reshape(F, ns), (1, S)).reshape(-1)])
    indptr = np.concatenate([[0], np.cumsum(lengths)])
    G = sp.csr_matrix((np.concatenate(data), np.concatenate(cols), indptr), shape=(seg.size, S * block))
    return G, rownorm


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
                    h_j . j_xy(tau_s) <= J_xy cos(pi/m),  |j_z(tau_s)| <= J_z   inside |j| <= j_max
                                                        (:func:`jerk_split`: J_xy^2 + J_z^2 = j_max^2)

    at the samples ``tau_s`` of every segment, with ``p^(r) = B_r(tau) c / T_i^r``; each limit row is multiplied
    by ``T_i^r`` so only right-hand sides depend on the durations. An interior waypoint given as NaN is a free
    knot: the trajectory passes it anywhere, continuous up to ``continuity`` there
    (:func:`~optplan.minsnap.basis.free_knot_rows`).
    """

    def __init__(self, waypoints: np.ndarray, durations: np.ndarray, corridor: _Corridor,
                 bounds: tuple[np.ndarray, np.ndarray], dimension: int, vehicle: VehicleProfile,
                 shape: SnapShape = SnapShape()) -> None:
        t0 = time.perf_counter()
        self.n = n = shape.degree + 1
        self.S = S = durations.size
        self.durations = np.asarray(durations, dtype=float)
        A1, m = equality_rows(self.durations, n, shape.continuity, shape.boundary_order)
        if not (np.isfinite(waypoints[0]).all() and np.isfinite(waypoints[-1]).all()):
            raise InputError("SnapQP", "waypoints", "start or goal",
                             "the first and last waypoints must be finite (only interior ones may be NaN: free knots)")
        free = np.isnan(waypoints[1:-1]).any(axis=1)
        rhs = equality_rhs(np.nan_to_num(waypoints), m)
        if free.any():
            A1, rhs = free_knot_rows(A1, rhs, S, free)
        self.A = sp.vstack([to_full_layout(A1, S, n, a) for a in range(3)], format="csr")
        self.b = rhs.T.reshape(-1)
        w = np.repeat(cost_weights(self.durations), 3)
        P = sp.kron(sp.diags(w), sp.csr_matrix(snap_gram(n)), format="csc")
        self.P = (P + P.T) / 2
        taus = np.linspace(0.0, 1.0, shape.samples + 1)[1:]
        rows = _inequality_rows(S, taus, corridor, bounds, dimension, vehicle, shape)
        self.seg, self._order, _tau_idx, _W, self._scale, self._offset = rows[:6]     # seg: each row's segment
        self.G, self._rownorm = _inequality_matrix(S, n, taus, rows)
        self.n_rows = self.seg.size
        self.build_time_s = time.perf_counter() - t0

    def rhs(self, durations: np.ndarray) -> np.ndarray:
        """Inequality right-hand sides for segment durations ``durations`` (a uniform scaling of the built ones)."""
        ratio = np.asarray(durations, dtype=float) / self.durations
        if not np.allclose(ratio, ratio[0], rtol=1e-12):
            raise InputError("SnapQP.rhs", "durations", "non-uniform", "only a uniform time scaling keeps the "
                             "continuity rows; build a new SnapQP")
        T = np.asarray(durations, dtype=float)[self.seg]
        h: np.ndarray = (self._scale * T ** self._order + self._offset) / self._rownorm
        return h
