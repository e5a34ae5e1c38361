"""The constrained minimum-snap QP: problem data as sparse matrices, three ways to solve it.

The problem is built once per waypoint set (:class:`SnapQP`); only right-hand sides (waypoints, corridor offsets,
limits times ``T_i^r``) depend on a uniform time scaling. Solvers:

``ACTIVE-SET`` (default)
    :class:`~optplan.minsnap.active_set.BandedActiveSet`: exact KKT solves on the block-banded system, the working
    set warm-started across re-solves; direct OSQP when it does not converge.
``OSQP``
    the ``osqp`` package directly on the sparse matrices (no cvxpy), set up once, warm-started across re-solves.
any other name of :func:`available_qp_solvers`
    through cvxpy, built lazily with ``cp.Parameter`` right-hand sides so a re-solve skips canonicalisation.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from enum import StrEnum

import numpy as np
import osqp
import scipy.sparse as sp

from optplan.errors import InputError, SolverError
from optplan.minsnap.active_set import BandedActiveSet
from optplan.minsnap.basis import basis, cost_weights, equality_rhs, equality_rows, snap_gram, to_full_layout
from optplan.vehicle import VehicleProfile

__all__ = ["available_qp_solvers", "SnapQP", "ACTIVE_SET", "OSQP_DIRECT", "OSQP_DEFAULTS", "BACKEND_ERRORS",
           "QPOutcome", "classify_status", "fallback_solvers", "jerk_split"]

log = logging.getLogger(__name__)

_QP_CAPABLE = ("OSQP", "CLARABEL", "PIQP", "PROXQP", "DAQP", "QPALM", "HIGHS", "SCS", "CVXOPT", "ECOS", "GUROBI",
               "MOSEK", "CPLEX", "XPRESS", "COPT")


ACTIVE_SET = "ACTIVE-SET"
"""Name of the banded active-set solver (default)."""
OSQP_DIRECT = "OSQP"
"""Name of the direct OSQP solver (the ``osqp`` package on the sparse matrices, not through cvxpy)."""
OSQP_DEFAULTS = {"eps_abs": 1e-5, "eps_rel": 1e-5, "eps_prim_inf": 1e-5, "max_iter": 10000, "polishing": True,
                 "warm_starting": True, "verbose": False, "time_limit": 2.0}
"""Settings of the direct OSQP solve (the exact projection and the dense check follow every solve)."""

_OSQP_STATUS = {"solved": "optimal", "solved inaccurate": "optimal_inaccurate", "primal infeasible": "infeasible",
                "primal infeasible inaccurate": "infeasible_inaccurate", "dual infeasible": "unbounded",
                "maximum iterations reached": "user_limit", "run time limit reached": "user_limit"}


BACKEND_ERRORS: tuple[type[BaseException], ...] = (SolverError, osqp.OSQPException, np.linalg.LinAlgError,
                                                   ArithmeticError)
"""Exceptions of a numerical backend that the stage turns into a status instead of raising (cvxpy's own solver
errors arrive as :class:`~optplan.errors.SolverError`: cvxpy is imported only when one of its solvers is used)."""


class QPOutcome(StrEnum):
    """What a solver's status means for the feasibility loop."""

    SOLVED = "solved"
    """A solution (``optimal`` or ``optimal_inaccurate``): check it densely."""
    INFEASIBLE = "infeasible"
    """The solver certified (primal) infeasibility: only slowing down can help."""
    STOPPED = "stopped"
    """The solver stopped short (iteration or time limit, cycling, singular working set, numerical error): it says
    nothing about the problem, so another solver is tried on the same one."""


def classify_status(status: str) -> QPOutcome:
    """The :class:`QPOutcome` of a status returned by :meth:`SnapQP.solve`."""
    if status in ("optimal", "optimal_inaccurate"):
        return QPOutcome.SOLVED
    if status in ("infeasible", "infeasible_inaccurate"):
        return QPOutcome.INFEASIBLE
    return QPOutcome.STOPPED


def is_native(solver: str) -> bool:
    """Whether ``solver`` is one of the two solvers that need no cvxpy (the active set and direct OSQP)."""
    return solver in (ACTIVE_SET, OSQP_DIRECT)


def fallback_solvers(solver: str) -> tuple[str, ...]:
    """Solvers to try, in order, when ``solver`` stops short: CLARABEL (interior point, certifies infeasibility)
    and the active-set method, whichever of them ``solver`` is not and is installed."""
    return tuple(s for s in ("CLARABEL", ACTIVE_SET) if s != solver and s in available_qp_solvers())


@functools.cache
def available_qp_solvers() -> tuple[str, ...]:
    """Names of the QP solvers: the active-set and direct OSQP solvers, then installed cvxpy solvers.

    Cached: what is installed does not change while the process runs, and cvxpy's check costs milliseconds (its
    import half a second: the two native solvers are known without it, :func:`is_native`)."""
    import cvxpy as cp

    installed = set(cp.installed_solvers())
    return (ACTIVE_SET, OSQP_DIRECT) + tuple(s for s in _QP_CAPABLE if s in installed and s != "OSQP")


JERK_XY_SHARE = 0.9
"""Share of the jerk limit given to the horizontal jerk polygon of a 3-D scene (the vertical part gets the rest of
the ball: ``sqrt(1 - 0.9^2) = 0.44`` of it); a 2-D scene's polygon gets the whole limit."""


def jerk_split(max_jerk: float, dimension: int) -> tuple[float, float]:
    """Horizontal and vertical jerk bounds ``(J_xy, J_z)`` of the QP with ``J_xy^2 + J_z^2 = max_jerk^2``: a
    horizontal polygon inside the disc of radius ``J_xy`` and ``|j_z| <= J_z`` keep ``|j| <= max_jerk``."""
    if dimension == 2:
        return float(max_jerk), 0.0
    return JERK_XY_SHARE * max_jerk, math.sqrt(1.0 - JERK_XY_SHARE ** 2) * max_jerk


def _polygon(m: int) -> np.ndarray:
    ang = 2 * np.pi * (np.arange(m) + 0.5) / m
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _inequality_rows(S: int, taus: np.ndarray, corridor, bounds_min: np.ndarray, bounds_max: np.ndarray,
                     dimension: int, vehicle: VehicleProfile, polygon_sides: int, limit_jerk: bool):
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
    bounds_min, bounds_max : array
        Position bounds (first ``dimension`` entries used).
    dimension : int
        2 or 3.
    vehicle : VehicleProfile
    polygon_sides : int
    limit_jerk : bool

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
    for order, lim_xy, up, down in ((1, vehicle.max_speed_xy, vehicle.max_speed_up, vehicle.max_speed_down),
                                    (2, vehicle.max_accel_xy, vehicle.max_accel_up, vehicle.max_accel_down)):
        fam += [(order, np.array([h[0], h[1], 0.0]), lim_xy * shrink, 0.0) for h in poly]
        if dimension == 3:
            fam += [(order, eye[2], up, 0.0), (order, -eye[2], down, 0.0)]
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


def _inequality_matrix(S: int, n: int, taus: np.ndarray, rows: tuple) -> tuple[sp.csr_matrix, np.ndarray]:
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
        rows = _inequality_rows(S, taus, corridor, bounds_min, bounds_max, dimension, vehicle, polygon_sides,
                                limit_jerk)
        seg, order, _tau_idx, _W, self._scale, self._offset = rows[:6]
        self._order = order
        self._seg = seg
        R = seg.size
        self.G, self._rownorm = _inequality_matrix(S, n, taus, rows)
        self.n_rows = R
        self.problem = None       # the cvxpy problem, built on first use
        self._osqp: osqp.OSQP | None = None
        self._osqp_options: dict = {}
        self._active: BandedActiveSet | None = None
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self.last_info: dict = {}
        self._osqp_iter = 0
        self.build_time_s = time.perf_counter() - t0
        self._canonicalised: set[str] = set()

    def _cvxpy_problem(self):
        import cvxpy as cp

        if self.problem is None:
            self.x = cp.Variable(3 * self.S * self.n)
            self.b_par = cp.Parameter(self.b.size)
            self.h_par = cp.Parameter(self.n_rows)
            self.b_par.value = self.b
            self.h_par.value = self.rhs(self.durations)
            self.problem = cp.Problem(cp.Minimize(cp.quad_form(self.x, cp.psd_wrap(self.P))),
                                      [self.A @ self.x == self.b_par, self.G @ self.x <= self.h_par])
        return self.problem

    def rhs(self, durations: np.ndarray) -> np.ndarray:
        """Inequality right-hand sides for segment durations ``durations`` (a uniform scaling of the built ones)."""
        ratio = np.asarray(durations, dtype=float) / self.durations
        if not np.allclose(ratio, ratio[0], rtol=1e-12):
            raise InputError("SnapQP.rhs", "durations", "non-uniform", "only a uniform time scaling keeps the "
                             "continuity rows; build a new SnapQP")
        T = np.asarray(durations, dtype=float)[self._seg]
        return (self._scale * T ** self._order + self._offset) / self._rownorm

    def canonicalise(self, solver: str, options: dict | None = None) -> float:
        """Prepare ``solver`` once (cvxpy canonicalisation, OSQP setup, active-set structure); returns seconds.

        ``options`` are the direct OSQP settings the later solves will use (merged over :data:`OSQP_DEFAULTS`;
        a solve with other options sets OSQP up again with those).
        """
        if solver in self._canonicalised:
            return 0.0
        t0 = time.perf_counter()
        if solver == ACTIVE_SET:
            self._active_solver()
        elif solver == OSQP_DIRECT:
            self._osqp_solver(options or {})
        else:
            self._cvxpy_problem().get_problem_data(solver)
        self._canonicalised.add(solver)
        return time.perf_counter() - t0

    def reset_warm_start(self) -> None:
        """Forget the working set and OSQP iterate of earlier solves (the next solve starts cold)."""
        self._last = None
        if self._active is not None:
            self._active.last_working_set = np.zeros(0, dtype=int)
        if self._osqp is not None:
            self._osqp = None
            self._canonicalised.discard(OSQP_DIRECT)

    def _active_solver(self) -> BandedActiveSet:
        if self._active is None:
            var_block = np.arange(3 * self.S * self.n) // (3 * self.n)
            self._active = BandedActiveSet(2 * self.P, self.A, self.G, var_block, self._seg)
        return self._active

    def _osqp_solver(self, options: dict) -> osqp.OSQP:
        """The direct OSQP solver set up with ``OSQP_DEFAULTS | options`` (set up again when they change)."""
        options = dict(options)
        if self._osqp is not None and options != self._osqp_options:
            log.debug("OSQP options changed (%s -> %s): setting OSQP up again", self._osqp_options, options)
            self._osqp = None
        if self._osqp is None:
            M = sp.vstack([self.A, self.G], format="csc")
            h = self.rhs(self.durations)
            self._osqp = osqp.OSQP()
            self._osqp.setup(sp.triu(2 * self.P, format="csc"), np.zeros(self.P.shape[0]), M,
                             np.concatenate([self.b, np.full(h.size, -np.inf)]), np.concatenate([self.b, h]),
                             **(OSQP_DEFAULTS | options))
            self._osqp_options = options
        return self._osqp

    def solve(self, durations: np.ndarray, solver: str, options: dict, *,
              fallback: bool = True) -> tuple[str, np.ndarray | None]:
        """Solve for uniformly scaled ``durations``; returns a cvxpy-style status and the coefficients (or None).

        ``ACTIVE-SET`` falls back to direct OSQP when it does not reach a KKT point and ``fallback`` is true
        (otherwise it returns ``"no_kkt_point (<reason>)"`` at once, for the caller to choose another solver);
        ``options`` reach the solver (direct OSQP: merged over :data:`OSQP_DEFAULTS`). Details of the last solve
        (solver used, iterations, solver time) are in :attr:`last_info`; :func:`classify_status` tells what the
        status means. A backend failure raises one of :data:`BACKEND_ERRORS`.
        """
        h = self.rhs(durations)
        t0 = time.perf_counter()
        if solver == ACTIVE_SET:
            res = self._active_solver().solve(self.b, h, **options)
            self.last_info = {"solver": ACTIVE_SET, "iterations": res.iterations, "status": res.status,
                              "active_rows": int(res.working_set.size), "solve_s": time.perf_counter() - t0}
            if res.status == "optimal":
                return "optimal", res.x
            if not fallback:
                return f"no_kkt_point ({res.status})", None
            log.debug("active set: %s after %d iterations; direct OSQP instead", res.status, res.iterations)
            st, x = self._solve_osqp(h, {})
            self.last_info |= {"fallback": OSQP_DIRECT, "fallback_status": st, "solve_s": time.perf_counter() - t0}
            return st, x
        if solver == OSQP_DIRECT:
            st, x = self._solve_osqp(h, options)
            self.last_info = {"solver": OSQP_DIRECT, "status": st, "solve_s": time.perf_counter() - t0,
                              "iterations": self._osqp_iter}
            return st, x
        import cvxpy as cp

        problem = self._cvxpy_problem()
        self.h_par.value = h
        try:
            problem.solve(solver=solver, **options)
        except cp.error.SolverError as e:
            raise SolverError(f"cvxpy {solver}: {e}") from e
        x = self.x.value
        self.last_info = {"solver": f"cvxpy {solver}", "status": problem.status, "solve_s": time.perf_counter() - t0}
        if x is None or not np.all(np.isfinite(x)):
            return problem.status, None
        return problem.status, np.asarray(x, dtype=float)

    def _solve_osqp(self, h: np.ndarray, options: dict) -> tuple[str, np.ndarray | None]:
        prob = self._osqp_solver(options)
        prob.update(u=np.concatenate([self.b, h]))
        if self._last is not None:
            prob.warm_start(x=self._last[0], y=self._last[1])
        res = prob.solve(raise_error=False)
        st = _OSQP_STATUS.get(str(res.info.status), str(res.info.status))
        self._osqp_iter = int(res.info.iter)
        if st in ("optimal", "optimal_inaccurate") and res.x is not None and np.all(np.isfinite(res.x)):
            self._last = (np.array(res.x), np.array(res.y))
            return st, np.array(res.x, dtype=float)
        return st, None
