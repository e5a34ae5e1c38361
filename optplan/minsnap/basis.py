"""Polynomial bases in normalised time, the snap cost, the equality constraints and the direct (KKT) solve.

Layout of the decision vector: ``x[(i * 3 + a) * n + k]`` is coefficient ``k`` (power ``tau^k``) of axis ``a`` of
segment ``i``, ``n = degree + 1``; it is ``coeffs.reshape(-1)`` of a :class:`~optplan.trajectory.Trajectory`.
"""

from __future__ import annotations

import functools
import logging
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from optplan.errors import InputError, SolverError
from optplan.trajectory import Trajectory, derivative_factors

__all__ = ["solve_unconstrained", "SnapKKT"]

log = logging.getLogger(__name__)

COST_ORDER = 4
"""Derivative whose squared integral is minimised (4: snap)."""


def basis(tau: np.ndarray | float, n: int, order: int) -> np.ndarray:
    """Rows ``d^order/dtau^order [1, tau, ..., tau^(n-1)]`` at each ``tau``, shape ``(len(tau), n)``."""
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    j = np.arange(n)
    fac = derivative_factors(n, order)
    p = np.maximum(j - order, 0)
    return np.where(j >= order, fac * tau[:, None] ** p, 0.0)


def snap_gram(n: int, order: int = COST_ORDER) -> np.ndarray:
    """``Q`` with ``c^T Q c = int_0^1 (d^order p / dtau^order)^2 dtau`` for ``p = sum_k c_k tau^k``."""
    j = np.arange(n)
    fac = derivative_factors(n, order)
    Q = np.zeros((n, n))
    hi = j[j >= order]
    if hi.size:
        J, K = np.meshgrid(hi, hi, indexing="ij")
        Q[np.ix_(hi, hi)] = fac[J] * fac[K] / (J + K - 2 * order + 1)
    return Q


def check_structure(degree: int, continuity: int, boundary_order: int) -> None:
    """Raise :class:`InputError` unless the degree admits the continuity and boundary conditions."""
    if isinstance(degree, bool) or not isinstance(degree, int) or degree < COST_ORDER + 1:
        raise InputError("MinsnapSettings", "degree", degree, f"expected an integer >= {COST_ORDER + 1}")
    if isinstance(continuity, bool) or not isinstance(continuity, int) or not 1 <= continuity <= degree - 1:
        raise InputError("MinsnapSettings", "continuity", continuity, f"expected an integer in 1..{degree - 1}")
    if (isinstance(boundary_order, bool) or not isinstance(boundary_order, int)
            or not 1 <= boundary_order or 2 * boundary_order + 2 > degree + 1):
        raise InputError("MinsnapSettings", "boundary_order", boundary_order,
                         f"expected an integer in 1..{(degree - 1) // 2} for degree {degree}")


def equality_rows(durations: np.ndarray, n: int, continuity: int, boundary_order: int) -> tuple[sp.csr_matrix, int]:
    """Per-axis equality constraints ``A1 c = b1`` of the problem in normalised time.

    Rows: position at both ends of every segment (right-hand side: the waypoints, filled by
    :func:`equality_rhs`); derivatives ``1..continuity`` continuous at interior waypoints,
    ``(1/T_i^r) p_i^(r)(1) = (1/T_{i+1}^r) p_{i+1}^(r)(0)`` multiplied by ``T_i^r`` and normalised; derivatives
    ``1..boundary_order`` zero at start and goal (rest). Returns ``A1`` (CSR, ``(m, S n)``) and the number of
    rows.
    """
    S = durations.size
    rows, cols, vals = [], [], []
    r0 = 0
    e0, e1 = basis(0.0, n, 0)[0], basis(1.0, n, 0)[0]
    k = np.arange(n)
    seg = np.arange(S)
    # positions: rows 0..S-1 start, S..2S-1 end
    for off, e in ((0, e0), (S, e1)):
        nz = np.nonzero(e)[0]
        rows.append(np.repeat(off + seg, nz.size))
        cols.append((seg[:, None] * n + nz[None, :]).reshape(-1))
        vals.append(np.tile(e[nz], S))
    r0 = 2 * S
    if S > 1:
        ratio = durations[:-1] / durations[1:]
        inner = np.arange(S - 1)
        for r in range(1, continuity + 1):
            b1, b0 = basis(1.0, n, r)[0], basis(0.0, n, r)[0]
            scale = 1.0 / np.max(np.abs(b1))
            rr = r0 + inner
            rows += [np.repeat(rr, n), np.repeat(rr, n)]
            cols += [(inner[:, None] * n + k).reshape(-1), ((inner[:, None] + 1) * n + k).reshape(-1)]
            vals += [np.tile(b1 * scale, S - 1), (-(ratio[:, None] ** r) * b0[None, :] * scale).reshape(-1)]
            r0 += S - 1
    for r in range(1, boundary_order + 1):
        for seg_i, tau in ((0, 0.0), (S - 1, 1.0)):
            b = basis(tau, n, r)[0]
            b = b / np.max(np.abs(b))
            rows.append(np.full(n, r0))
            cols.append(seg_i * n + k)
            vals.append(b)
            r0 += 1
    A1 = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r0, S * n))
    A1.eliminate_zeros()
    return A1, r0


def equality_rhs(waypoints: np.ndarray, m: int) -> np.ndarray:
    """Right-hand sides of :func:`equality_rows` for the three axes, shape ``(m, 3)``."""
    S = waypoints.shape[0] - 1
    b = np.zeros((m, 3))
    b[:S] = waypoints[:-1]
    b[S:2 * S] = waypoints[1:]
    return b


def free_knot_rows(A1: sp.csr_matrix, rhs: np.ndarray, S: int, free: np.ndarray) -> tuple[sp.csr_matrix,
                                                                                           np.ndarray]:
    """The equalities of :func:`equality_rows` with the knots ``free`` (a mask over the ``S - 1`` interior knots)
    no longer pinned to their waypoints: at a free knot ``j`` (between segments ``j - 1`` and ``j``) the end
    position row of segment ``j - 1`` becomes position continuity, ``p_{j-1}(1) - p_j(0) = 0``, and the start
    position row of segment ``j`` goes. Returns the rows and their right-hand sides (``rhs`` of
    :func:`equality_rhs`, ``(m, 3)``) without those rows."""
    j = np.flatnonzero(np.asarray(free, dtype=bool)) + 1
    if not j.size:
        return A1, rhs
    m = A1.shape[0]
    combine = sp.eye(m, format="csr") - sp.csr_matrix((np.ones(j.size), (S + j - 1, j)), shape=(m, m))
    b = rhs.copy()
    b[S + j - 1] = 0.0
    keep = np.ones(m, dtype=bool)
    keep[j] = False
    return sp.csr_matrix(combine @ A1)[keep], b[keep]


def cost_weights(durations: NDArray[np.float64]) -> np.ndarray:
    """Per-segment weights ``(T_ref / T_i)^(2 order - 1)``: ``int snap^2 dt = sum_i c_i^T Q c_i / T_i^7``, scaled."""
    t_ref = float(np.exp(np.mean(np.log(durations))))
    return (t_ref / durations) ** (2 * COST_ORDER - 1)


def per_axis_cost(durations: np.ndarray, n: int) -> sp.csr_matrix:
    """Block-diagonal ``H1 = diag(w_i Q)`` acting on one axis, ``(S n, S n)``."""
    Q = snap_gram(n)
    return sp.kron(sp.diags(cost_weights(durations)), sp.csr_matrix(Q), format="csr")


def to_full_layout(M1: sp.spmatrix, S: int, n: int, axis: int, n_axes: int = 3) -> sp.csr_matrix:
    """Map columns of a per-axis matrix (``i n + k``) to the full layout (``(i 3 + axis) n + k``)."""
    M1 = sp.coo_matrix(M1)
    i, k = np.divmod(M1.col, n)
    return sp.csr_matrix((M1.data, (M1.row, (i * n_axes + axis) * n + k)), shape=(M1.shape[0], S * n_axes * n))


def project_onto_equalities(x: np.ndarray, A: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
    """The least-norm correction of ``x`` onto ``A x = b``: ``x - A^T (A A^T)^{-1} (A x - b)`` (sparse solve)."""
    res = A @ x - b
    AAt = (A @ A.T).tocsc()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", spla.MatrixRankWarning)
            lam = spla.spsolve(AAt, res)
    except (RuntimeError, spla.MatrixRankWarning) as e:   # singular factor
        raise SolverError(f"projection onto the continuity constraints failed: {e}") from e
    out: np.ndarray = x - A.T @ lam
    if not np.all(np.isfinite(out)):   # spsolve warns and returns NaN on a numerically singular A A^T
        raise SolverError("projection onto the continuity constraints returned non-finite values")
    return out


def _banded_kkt(H1: sp.csr_matrix, A1: sp.csr_matrix, n: int) -> tuple[sp.csc_matrix, np.ndarray]:
    """The KKT matrix ``[[H1, A1^T], [A1, 0]]`` with unknowns interleaved by segment, so that it is banded.

    Unknown order: coefficients of segment 0, the multipliers of the rows whose last column lies in segment 0,
    coefficients of segment 1, ... The bandwidth is about ``2 n + rows per segment``, independent of the number
    of segments, so a factorisation without column reordering costs time linear in the number of segments.
    Returns the permuted matrix (CSC) and ``inv`` with ``x_original = x_permuted[inv]``.
    """
    nv = H1.shape[0]
    m = A1.shape[0]
    last_seg = np.maximum.reduceat(A1.indices, A1.indptr[:-1]) // n
    key = np.concatenate([(np.arange(nv) // n) * 2, last_seg * 2 + 1])
    perm = np.argsort(key, kind="stable")          # new position j holds original unknown perm[j]
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)               # original unknown i sits at new position inv[i]
    Hc, Ac = H1.tocoo(), A1.tocoo()
    rows = np.concatenate([Hc.row, Ac.row + nv, Ac.col])
    cols = np.concatenate([Hc.col, Ac.col, Ac.row + nv])
    vals = np.concatenate([Hc.data, Ac.data, Ac.data])
    N = nv + m
    return sp.csc_matrix((vals, (inv[rows], inv[cols])), shape=(N, N)), inv


class SnapKKT:
    """The equality-only minimum-snap problem of one waypoint set, ready to be solved at many durations.

    The KKT matrix's sparsity, its interleaved banded order (:func:`_banded_kkt`) and the values that do not
    depend on the durations are built once; a solve fills in the cost weights ``(T_ref / T_i)^7`` and the
    continuity rows' ratios ``(T_i / T_{i+1})^r``, factors (SuperLU, no reordering) and solves for the three axes.
    The time allocation (:mod:`optplan.minsnap.allocation`) solves the same waypoints dozens of times.
    """

    def __init__(self, waypoints: np.ndarray, degree: int = 7, continuity: int = 4, boundary_order: int = 3):
        w = np.asarray(waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2 or not np.all(np.isfinite(w)):
            raise InputError("solve_unconstrained", "waypoints", list(w.shape), "expected a finite (k >= 2, 3) array")
        check_structure(degree, continuity, boundary_order)
        self.n = n = degree + 1
        self.S = S = w.shape[0] - 1
        self.continuity = continuity
        A1, m = equality_rows(np.ones(S), n, continuity, boundary_order)
        A1 = A1.tocoo()
        H1 = per_axis_cost(np.ones(S), n).tocoo()
        H1.eliminate_zeros()
        # what scales each entry: a segment's cost weight, a junction's ratio to the power r, or nothing (last)
        n_factors = S + continuity * (S - 1) + 1
        group_a = np.full(A1.nnz, n_factors - 1)
        if S > 1:
            rr = A1.row - 2 * S
            order, junction = rr // (S - 1) + 1, rr % (S - 1)
            second = (rr >= 0) & (rr < continuity * (S - 1)) & (A1.col // n == junction + 1)
            group_a[second] = S + (order[second] - 1) * (S - 1) + junction[second]
        ids_h = sp.csr_matrix((np.arange(H1.nnz) + 1.0, (H1.row, H1.col)), shape=H1.shape)
        ids_a = sp.csr_matrix((np.arange(A1.nnz) + 1.0 + H1.nnz, (A1.row, A1.col)), shape=A1.shape)
        self._K, self._inv = _banded_kkt(ids_h, ids_a, n)          # data: entry ids (A^T shares A's ids)
        entry = self._K.data.astype(int) - 1
        self._values = np.concatenate([H1.data, A1.data])[entry]
        self._groups = np.concatenate([H1.row // n, group_a])[entry]
        self._factors = np.ones(n_factors)
        rhs = np.zeros((S * n + m, 3))
        rhs[S * n:] = equality_rhs(w, m)
        self._rhs = rhs[np.argsort(self._inv)]

    def _values_at(self, T: np.ndarray) -> np.ndarray:
        """The KKT matrix's nonzeros at durations ``T`` (checked: ``S`` finite durations > 0 s)."""
        S = self.S
        if T.size != S or not np.all(np.isfinite(T)) or np.any(T <= 0):
            raise InputError("solve_unconstrained", "durations", T.tolist(), f"expected {S} finite durations > 0 s")
        f = self._factors
        f[:S] = cost_weights(T)
        if S > 1:
            ratio = T[:-1] / T[1:]
            f[S:-1] = (ratio[None, :] ** np.arange(1, self.continuity + 1)[:, None]).reshape(-1)
        values: np.ndarray = self._values * f[self._groups]
        return values

    def _solve_kkt(self, K: sp.csc_matrix, rhs: np.ndarray) -> np.ndarray:
        try:
            sol: np.ndarray = spla.splu(K, permc_spec="NATURAL").solve(rhs)
        except RuntimeError as e:
            raise SolverError(f"the minimum-snap KKT system is singular ({e}); check degree/continuity") from e
        if not np.all(np.isfinite(sol)):
            raise SolverError("the minimum-snap KKT solve returned non-finite values")
        return sol

    def solve(self, durations: np.ndarray) -> Trajectory:
        """The minimum-snap trajectory through the waypoints at ``durations`` (s, one per segment)."""
        T = np.asarray(durations, dtype=float).reshape(-1)
        S, n = self.S, self.n
        self._K.data = self._values_at(T)
        sol = self._solve_kkt(self._K, self._rhs)[self._inv]
        coeffs = sol[:S * n].reshape(S, n, 3).transpose(0, 2, 1)
        return Trajectory(T, np.ascontiguousarray(coeffs))

    def solve_many(self, durations: np.ndarray) -> np.ndarray:
        """The coefficients ``(m, S, 3, n)`` of the trajectories at each row of ``durations`` ``(m, S)``, from one
        factorisation of the block-diagonal matrix of their KKT systems: each block is factored as alone (SuperLU
        pivots within a block's columns, no reordering), so each row's coefficients are those of :meth:`solve`."""
        Ts = np.asarray(durations, dtype=float).reshape(-1, self.S)
        m, K, N = len(Ts), self._K, self._K.shape[0]
        data = np.concatenate([self._values_at(T) for T in Ts])
        indices = (K.indices[None, :] + N * np.arange(m)[:, None]).reshape(-1)
        indptr = np.concatenate([[0], (K.indptr[1:][None, :] + K.nnz * np.arange(m)[:, None]).reshape(-1)])
        blocks = sp.csc_matrix((data, indices, indptr), shape=(m * N, m * N))
        sol = self._solve_kkt(blocks, np.tile(self._rhs, (m, 1))).reshape(m, N, 3)[:, self._inv]
        return np.ascontiguousarray(sol[:, :self.S * self.n].reshape(m, self.S, self.n, 3).transpose(0, 1, 3, 2))


def solve_unconstrained(waypoints: np.ndarray, durations: np.ndarray, degree: int = 7, continuity: int = 4,
                        boundary_order: int = 3) -> Trajectory:
    """Minimum-snap trajectory through fixed waypoints with fixed durations, no inequalities: one sparse KKT solve.

    Solves, independently per axis, with ``c_i`` the coefficients of segment ``i`` in ``tau in [0, 1]``::

        minimise    sum_i  (1 / T_i^7) c_i^T Q c_i          (= integral of squared snap over time)
        subject to  p_i(0) = w_i,  p_i(1) = w_{i+1}                            (waypoints)
                    p_i^(r)(1) / T_i^r = p_{i+1}^(r)(0) / T_{i+1}^r, r = 1..continuity   (interior waypoints)
                    p^(r) = 0 at start and goal,  r = 1..boundary_order          (rest)

    by factoring the sparse, block-banded KKT matrix ``[[H, A^T], [A, 0]]`` once (SuperLU) and solving for the
    three axes at once; the cost grows linearly with the number of segments.

    Parameters
    ----------
    waypoints : array, shape (S + 1, 3)
        Metres.
    durations : array, shape (S,)
        Seconds, > 0.
    degree, continuity, boundary_order : int
        Polynomial degree; highest derivative continuous at interior waypoints; highest derivative held at zero
        at start and goal.

    Raises
    ------
    InputError
        On bad shapes or values. :class:`SolverError` if the KKT system is singular.
    """
    traj = SnapKKT(waypoints, degree, continuity, boundary_order).solve(durations)   # both check their input
    log.debug("direct minimum-snap solve: %d segments", traj.n_segments)
    return traj


@functools.lru_cache(maxsize=32)
def rest_to_rest_peaks(degree: int, boundary_order: int) -> tuple[float, float, float]:
    """Peak ``|s'|, |s''|, |s'''|`` of the lowest-snap rest-to-rest profile ``s: [0,1] -> [0,1]``.

    With ``s(0)=0, s(1)=1`` and derivatives ``1..boundary_order`` zero at both ends, a straight segment of length
    ``L`` flown in ``T`` has peak speed ``s'_max L / T``, acceleration ``s''_max L / T^2``, jerk ``s'''_max L / T^3``.
    Cached per ``(degree, boundary_order)`` (it costs one direct solve and 2001 evaluations).
    """
    tr = solve_unconstrained(np.array([[0.0, 0, 0], [1.0, 0, 0]]), np.array([1.0]), degree,
                             min(boundary_order, degree - 1), boundary_order)
    tau = np.linspace(0, 1, 2001)
    return tuple(float(np.max(np.abs(tr.evaluate(tau, r)[:, 0]))) for r in (1, 2, 3))  # type: ignore[return-value]

