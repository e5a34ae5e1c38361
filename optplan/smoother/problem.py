"""The smoothing program, built once per (field, N, constraint samples) as CasADi expressions.

Decision variables: the ``n = N - 2`` interior points ``X`` (``d x n``); the endpoints are parameters.
Parameters ``q = (start, goal, h_0, L_0)``: the initial path's even spacing and length, so that a new start, goal
or initial path reuses the program. With ``P = [start, X, goal]``, ``D_i = P_{i+1} - P_i``:

    minimise    w_s sum |D_{i+1} - D_i|^2 / h_0^3 + w_l (N - 1) sum |D_i|^2 / L_0 + w_f h_0 sum U(P_i) / u_safe
    subject to  c(P_i) <= b_i                          interior points,            c(p) = log U(p) - log u_safe
                c(P_i + t_j D_i) <= b_ij               t_j = j / (k + 1), j = 1..k, every segment
                |D_i|^2 / h_0^2 <= (s_max / h_0)^2     maximum spacing
                sum_i sqrt(|D_i|^2 + eps) / L_0 <= (L_in + (N - 1) sqrt(eps)) / L_0     no longer than the input
                b_min <= P_i <= b_max                  workspace (variable bounds)

``U`` is the safe zone's field (:attr:`apf.SafeZone.field`): its named function ``U`` is called, unchanged, on
an SX point to make the small per-point function ``c`` (and ``field.expr`` for the cost's field term), and CasADi
differentiates the apf expression itself, so the gradient and Hessian the solver receives are the exact ones.
The field constraints are taken in logarithms: away from a box ``log U`` falls about linearly with the distance
(slope ``-gamma``), so the linearisations an SQP method relies on stay good over a step, and the constraint is
scaled in nepers whatever ``u_safe`` is. The upper bounds ``b`` (0, relaxed where the initial path itself is
outside the safe zone) are solver arguments, not part of the program, and so is the length cap's ``L_in`` (the
length of the path handed to the smoother: :meth:`SmoothingProblem.length_bound`). The cap's ``eps``
(:data:`LENGTH_EPS_M2`) makes it differentiable where two points meet; it lets the length exceed ``L_in`` by at
most ``(N - 1) sqrt(eps)`` (``1e-4`` m at N = 100), which the smoother removes after the solve.

How it is built, and why it is cheap: the program is an MX graph that calls ``c`` through ``map`` over the
``M = n + k (N - 1)`` evaluation points ``Z = [X, Q]``, never expanded as a whole (expanding and differentiating
the whole SX graph costs time in proportion to N x samples x boxes). The Hessian of the Lagrangian is given to
the solver as its exact block structure: every evaluation point is an affine function of at most two
consecutive points, ``z_m = sum_v a_mv P_v``, so

    hess_x L = lam_f hess(quadratic cost + spacing part) + sum_m sum_{v, w} a_mv a_mw H_m,
    H_m = hess_p (lam_m c + lam_f w_f h_0 U / u_safe)(z_m)   (d x d, CasADi AD of the apf field at one point),

assembled by one constant sparse matrix from the mapped per-point Hessians. The quadratic part's Hessian is
CasADi AD of a small SX expression (no field in it). With boxes as parameters the constraints' Jacobian is given
by the same structure (row ``m`` is ``grad c(z_m)' sum_v a_mv``): :attr:`SmoothingProblem.jacobian`, which IPOPT
takes, where CasADi's own AD of the mapped field costs ten times as much (``t_wall_nlp_jac_g`` 2.2 s against 0.2 s
in the last round at 5,000 boxes).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from apf import Field, SafeZone
from apf.obstacles.box import Box, slot_field

__all__ = ["LENGTH_EPS_M2", "SmoothingProblem", "build_problem"]

LOCAL_FLOOR = 1e-9
"""With boxes as parameters, the field constraint is on ``U + LOCAL_FLOOR u_safe``."""

LENGTH_EPS_M2 = 1e-12
"""``eps`` of the length cap ``sum_i sqrt(|D_i|^2 + eps)``, m^2: smooth where two points meet, 1 um per segment."""


@dataclass(frozen=True)
class SmoothingProblem:
    """The program's expressions and the layout of its constraint vector.

    Attributes
    ----------
    nlp : dict
        ``{"x", "p", "f", "g"}`` as :func:`casadi.nlpsol` takes it (MX).
    points : int
        N.
    dimension : int
        d.
    samples_per_segment : int
        k, the field samples between consecutive points.
    functions : casadi.Function
        ``(x, p) -> (f, g)``: the program evaluated outside the solver (tests, diagnostics).
    hessian : casadi.Function
        ``(x, p, lam_f, lam_g) -> hess_x L``, the exact Hessian of the Lagrangian ``lam_f f + lam_g' g`` by its
        block structure (full symmetric; :func:`casadi.triu` of it for IPOPT).
    jacobian : casadi.Function or None
        With boxes as parameters (``slots > 0``), ``(x, p) -> (g, jac_x g)`` as :func:`casadi.nlpsol`'s ``jac_g``
        option takes it: the field rows' exact Jacobian by the same structure (each row the gradient of ``c`` at its
        evaluation point times ``a_mv``); ``None`` otherwise (CasADi differentiates ``g``).
    """

    nlp: dict[str, ca.MX]
    points: int
    dimension: int
    samples_per_segment: int
    functions: ca.Function
    hessian: ca.Function
    slots: int = 0
    """Boxes each evaluation point carries as parameters (0: the safe zone's field is built in)."""
    jacobian: ca.Function | None = None

    @property
    def n_interior(self) -> int:
        return self.points - 2

    @property
    def n_field(self) -> int:
        """Number of field constraints: interior points, then segment samples (sample j of all segments, j = 1..k)."""
        return self.n_interior + (self.points - 1) * self.samples_per_segment

    @property
    def n_constraints(self) -> int:
        """Field constraints, then the spacing of every segment, then the length cap (one row)."""
        return self.n_field + (self.points - 1) + 1

    def length_bound(self, length: float, length0: float) -> float:
        """The length cap's upper bound (``ubg``) for a smoothed path no longer than ``length`` metres; the row is
        scaled by the initial path's length ``length0`` (the parameter ``L_0``), so it reads about 1."""
        return (float(length) + (self.points - 1) * float(np.sqrt(LENGTH_EPS_M2))) / float(length0)

    def sample_fractions(self) -> np.ndarray:
        """``t_j`` of the segment samples."""
        k = self.samples_per_segment
        return np.arange(1, k + 1) / (k + 1)

    def parameters(self, start: np.ndarray, goal: np.ndarray, h0: float, length0: float,
                   boxes: np.ndarray | None = None) -> np.ndarray:
        """``q``; ``boxes`` (with :attr:`slots`): ``(3 d + 2, slots M)``, each evaluation point's boxes in turn."""
        extra = np.zeros(0) if boxes is None else np.asarray(boxes, dtype=float).ravel(order="F")
        return np.concatenate([start, goal, [h0, length0], extra])

    def hess_lag(self, upper: bool) -> ca.Function:
        """The Hessian of the Lagrangian as :func:`casadi.nlpsol`'s ``hess_lag`` option takes it: the upper
        triangle when ``upper`` (IPOPT), else the full symmetric matrix (SQP methods)."""
        if not upper:
            return self.hessian
        x, q = ca.MX.sym("x", self.hessian.sparsity_in(0)), ca.MX.sym("p", self.hessian.sparsity_in(1))
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.hessian.sparsity_in(3))
        H = ca.triu(self.hessian(x, q, lam_f, lam_g))
        return ca.Function("nlp_hess_l", [x, q, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"],
                           ["triu_hess_gamma_x_x"])


def _quadratic_part(d: int, N: int, w_s: float, w_l: float) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``(P, q, cost)`` of the field-free cost as an SX expression of the N points (endpoints included)."""
    P = ca.SX.sym("P", d, N)
    q = ca.SX.sym("q", 2 * d + 2)
    h0, L0 = q[2 * d], q[2 * d + 1]
    D = P[:, 1:] - P[:, :-1]
    D2 = D[:, 1:] - D[:, :-1]
    return P, q, w_s * ca.sumsqr(D2) / h0 ** 3 + w_l * (N - 1) * ca.sumsqr(D) / L0


def _terms(N: int, fractions: np.ndarray) -> list[list[tuple[int, float]]]:
    """``z_m = sum_v a_mv X_v`` of every evaluation point: its ``(v, a_mv)``, the interior points first, then
    sample ``t_j`` of every segment for each j (segment i runs from ``P_i`` to ``P_{i+1}``; ``P_v`` is variable
    ``v - 1`` when ``1 <= v <= N - 2``)."""
    n = N - 2
    terms: list[list[tuple[int, float]]] = [[(i, 1.0)] for i in range(n)]
    for t in fractions:
        for i in range(N - 1):
            terms.append([(v - 1, a) for v, a in ((i, 1.0 - t), (i + 1, t)) if 1 <= v <= n])
    return terms


def _chain(d: int, N: int, fractions: np.ndarray) -> ca.DM:
    """``dZ / dx``: the constant sparse ``(d M, d n)`` matrix of ``vec(Z) = A x`` (each evaluation point's
    ``a_mv`` times the identity in the columns of ``X_v``)."""
    terms = _terms(N, fractions)
    rows: list[int] = []
    cols: list[int] = []
    coef: list[float] = []
    for m, pairs in enumerate(terms):
        for v, a in pairs:
            rows += range(m * d, m * d + d)
            cols += range(v * d, v * d + d)
            coef += [a] * d
    return ca.DM.triplet(rows, cols, coef, d * len(terms), d * (N - 2))


def _assembly(d: int, N: int, fractions: np.ndarray) -> tuple[ca.Sparsity, ca.DM]:
    """Sparsity of ``sum_m A_m' H_m A_m`` (full, ``d n x d n``) and the constant matrix taking the stacked
    per-point Hessian blocks ``vec([H_0, ..., H_{M-1}])`` (each ``d x d``) to its nonzeros."""
    n = N - 2
    terms = _terms(N, fractions)
    rr: np.ndarray
    cc: np.ndarray
    rr, cc = np.meshgrid(np.arange(d), np.arange(d), indexing="ij")
    rr, cc = rr.ravel(), cc.ravel()
    row_parts: list[np.ndarray] = []
    col_parts: list[np.ndarray] = []
    src_parts: list[np.ndarray] = []
    coef_parts: list[np.ndarray] = []
    for m, pairs in enumerate(terms):
        for v, a in pairs:
            for w, b in pairs:
                row_parts.append(v * d + rr)
                col_parts.append(w * d + cc)
                src_parts.append((m * d + cc) * d + rr)      # column-major position of H_m[r, c] in the stacked blocks
                coef_parts.append(np.full(d * d, a * b))
    if not row_parts:
        return ca.Sparsity(d * n, d * n), ca.DM(0, 0)
    rows, cols, src, coef = (np.concatenate(v) for v in (row_parts, col_parts, src_parts, coef_parts))
    key = cols * (d * n) + rows                        # column-major order, as CasADi stores nonzeros
    uniq, target = np.unique(key, return_inverse=True)
    sp = ca.Sparsity.triplet(d * n, d * n, (uniq % (d * n)).tolist(), (uniq // (d * n)).tolist())
    T = ca.DM.triplet(target.tolist(), src.tolist(), coef.tolist(), len(uniq), d * d * len(terms))
    return sp, T


def build_problem(safe_zone: SafeZone, points: int, samples_per_segment: int, weights: tuple[float, float, float],
                  slots: int = 0) -> SmoothingProblem:
    """Build the smoothing program (see the module docstring) for N = ``points``.

    With ``slots`` > 0 the safe zone's boxes are not in the program: each evaluation point carries ``slots`` boxes
    of its own as parameters (:func:`apf.obstacles.box.box_slots`, after the four of ``q``: the boxes near that
    point), the field there being theirs plus the other obstacles' (built in). The caller bounds what the boxes
    left out can add (:func:`apf.obstacles.box.far_bound`) and lowers the field bounds by it, so the safe zone's
    proof holds wherever the points stay within the reach it assumed.
    """
    field = safe_zone.field
    d = field.dimension
    N, n, k = points, points - 2, samples_per_segment
    M = n + k * (N - 1)
    w_s, w_l, w_f = weights
    u_safe = safe_zone.u_safe
    log_u = float(np.log(u_safe))
    rows = 3 * d + 2
    # the small per-point functions, from the apf's own U (SX, exact AD), and the point's own boxes
    p = ca.SX.sym("p", d)
    S = ca.SX.sym("boxes", rows, slots)
    if slots:
        rest = [o for o in field.obstacles if not isinstance(o, Box)]
        u = slot_field(p, S) + (Field(rest, d).U(p) if rest else 0)
        # a point's few boxes can leave U near 0, where log's Hessian (1/U^2) overflows: a floor far below
        # u_safe, on the conservative side (the bound is on U + floor)
        c = ca.log(u + LOCAL_FLOOR * u_safe) - log_u
    else:
        u = field.U(p)
        c = ca.log(ca.fmax(u, 1e-300)) - log_u    # far from every box (or with none) U underflows to 0: no -inf
    c_fun = ca.Function("log_field", [p, S], [c], ["p", "boxes"], ["c"])
    u_fun = ca.Function("field", [p, S], [u], ["p", "boxes"], ["U"])
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    h_fun = ca.Function("field_hess", [p, a, b, S], [ca.densify(ca.hessian(a * c + b * u, p)[0])],
                        ["p", "lam_c", "lam_u", "boxes"], ["H"])
    # the field-free part of the cost, as a small SX function of all N points
    Ps, qs, quad = _quadratic_part(d, N, w_s, w_l)
    quad_fun = ca.Function("smoothing_quadratic", [Ps, qs], [quad])

    x = ca.MX.sym("x", d * n)
    q = ca.MX.sym("q", 2 * d + 2 + rows * slots * M)
    h0 = q[2 * d]
    boxes = ca.reshape(q[2 * d + 2:], rows, slots * M)            # the evaluation points' boxes, point by point
    fractions = np.arange(1, k + 1) / (k + 1)

    def layout(xv: ca.MX, qv: ca.MX) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX]:
        X = ca.reshape(xv, d, n)
        P = ca.horzcat(qv[:d], X, qv[d:2 * d])
        D = P[:, 1:] - P[:, :-1]                     # d x (N - 1)
        Z = ca.horzcat(X, *[P[:, :-1] + t * D for t in fractions])   # d x M, M = n + k (N - 1)
        return X, P, D, Z

    X, P, D, Z = layout(x, q[:2 * d + 2])
    f = quad_fun(P, q[:2 * d + 2])
    if w_f > 0:
        f = f + w_f * h0 * ca.sum2(u_fun.map(n)(X, boxes[:, :slots * n])) / u_safe
    g_rest = ca.vertcat((ca.sum1(D ** 2) / h0 ** 2).T, ca.sum2(ca.sqrt(ca.sum1(D ** 2) + LENGTH_EPS_M2)) / q[2 * d + 1])
    g = ca.vertcat(c_fun.map(M)(Z, boxes).T, g_rest)
    nlp = {"x": x, "p": q, "f": f, "g": g}
    fun = ca.Function("smoothing_fg", [x, q], [f, g], ["x", "p"], ["f", "g"])

    # with boxes as parameters, the exact Jacobian of the constraints by the same structure: row m is
    # grad c(z_m)' dz_m/dx
    jacobian = None
    if slots:
        dc_fun = ca.Function("log_field_grad", [p, S], [c, ca.gradient(c, p)], ["p", "boxes"], ["c", "grad_c"])
        c_row, grad = dc_fun.map(M)(Z, boxes)                            # 1 x M, d x M
        per_point = ca.MX(ca.Sparsity.triplet(M, d * M, np.repeat(np.arange(M), d).tolist(), list(range(d * M))),
                          ca.vec(grad))                                   # block-diagonal: row m holds grad c(z_m)'
        jac = ca.vertcat(ca.mtimes(per_point, _chain(d, N, fractions)), ca.jacobian(g_rest, x))
        jacobian = ca.Function("nlp_jac_g", [x, q], [ca.vertcat(c_row.T, g_rest), jac], ["x", "p"],
                               ["g", "jac_g_x"])

    # exact Hessian of the Lagrangian by its structure
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", M + N)
    lam_s = ca.SX.sym("lam_s", N)             # the spacing rows, then the length cap
    lf = ca.SX.sym("lam_f")
    Ds = Ps[:, 1:] - Ps[:, :-1]
    rest_cost = lf * quad + ca.dot(lam_s[:N - 1], (ca.sum1(Ds ** 2) / qs[2 * d] ** 2).T) \
        + lam_s[N - 1] * ca.sum2(ca.sqrt(ca.sum1(Ds ** 2) + LENGTH_EPS_M2)) / qs[2 * d + 1]
    Xs = ca.vec(Ps[:, 1:-1])
    rest_h = ca.Function("smoothing_rest_hess", [Ps, qs, lf, lam_s], [ca.hessian(rest_cost, Xs)[0]])
    lam_u = lam_f * w_f * h0 / u_safe
    b_row = ca.horzcat(ca.repmat(lam_u, 1, n), ca.MX(1, M - n))
    H_rest = rest_h(P, q[:2 * d + 2], lam_f, lam_g[M:])
    sp, T = _assembly(d, N, fractions)
    if T.numel():
        blocks = h_fun.map(M)(Z, lam_g[:M].T, b_row, boxes)     # d x (d M)
        H = H_rest + ca.MX(sp, ca.mtimes(T, ca.vec(blocks)))
    else:
        H = H_rest
    hess = ca.Function("smoothing_hess_l", [x, q, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"],
                       ["hess_gamma_x_x"])
    return SmoothingProblem(nlp=nlp, points=N, dimension=d, samples_per_segment=k, functions=fun, hessian=hess,
                            jacobian=jacobian, slots=slots)
