"""The smoothing program, built once per (field, N, constraint samples) as CasADi expressions.

Decision variables: the ``n = N - 2`` interior points ``X`` (``d x n``); the endpoints are parameters.
Parameters ``q = (start, goal, h_0, L_0)``: the initial path's even spacing and length, so that a new start, goal
or initial path reuses the program. With ``P = [start, X, goal]``, ``D_i = P_{i+1} - P_i``:

    minimise    w_s sum |D_{i+1} - D_i|^2 / h_0^3 + w_l (N - 1) sum |D_i|^2 / L_0 + w_f h_0 sum U(P_i) / u_safe
    subject to  log U(P_i) - log u_safe <= 0                interior points
                log U(P_i + t_j D_i) - log u_safe <= 0      t_j = j / (k + 1), j = 1..k, every segment
                |D_i|^2 / h_0^2 <= (s_max / h_0)^2          maximum spacing
                b_min <= P_i <= b_max                      workspace (variable bounds)

``U`` is the safe zone's field (:attr:`apf.SafeZone.field`) called unchanged on the MX matrices through
``field.expr`` (a ``map`` of the named ``U`` function): CasADi differentiates the apf expression itself, so the
gradient and Hessian the solver receives are the exact ones, and the symbolic size does not grow with N.
The field constraints are taken in logarithms: away from a box ``log U`` falls about linearly with the distance
(slope ``-gamma``), so the linearisations an SQP method relies on stay good over a step, and the constraint is
scaled in nepers whatever ``u_safe`` is. The upper bounds (0, relaxed next to the endpoints) are solver
arguments, not part of the program.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from apf import SafeZone

__all__ = ["SmoothingProblem", "build_problem"]


@dataclass(frozen=True)
class SmoothingProblem:
    """The program's expressions and the layout of its constraint vector.

    Attributes
    ----------
    nlp : dict
        ``{"x", "p", "f", "g"}`` as :func:`casadi.nlpsol` takes it.
    points : int
        N.
    dimension : int
        d.
    samples_per_segment : int
        k, the field samples between consecutive points.
    functions : casadi.Function
        ``(x, p) -> (f, g)``: the program evaluated outside the solver (tests, diagnostics).
    """

    nlp: dict
    points: int
    dimension: int
    samples_per_segment: int
    functions: ca.Function

    @property
    def n_interior(self) -> int:
        return self.points - 2

    @property
    def n_field(self) -> int:
        """Number of field constraints: interior points, then segment samples (sample j of all segments, j = 1..k)."""
        return self.n_interior + (self.points - 1) * self.samples_per_segment

    @property
    def n_constraints(self) -> int:
        return self.n_field + (self.points - 1)

    def sample_fractions(self) -> np.ndarray:
        """``t_j`` of the segment samples."""
        k = self.samples_per_segment
        return np.arange(1, k + 1) / (k + 1)

    def parameters(self, start: np.ndarray, goal: np.ndarray, h0: float, length0: float) -> np.ndarray:
        return np.concatenate([start, goal, [h0, length0]])


def build_problem(safe_zone: SafeZone, points: int, samples_per_segment: int, weights: tuple[float, float, float]
                  ) -> SmoothingProblem:
    """Build the smoothing program (see the module docstring) for N = ``points``."""
    d = safe_zone.field.dimension
    N, n, k = points, points - 2, samples_per_segment
    w_s, w_l, w_f = weights
    x = ca.MX.sym("x", d * n)
    q = ca.MX.sym("q", 2 * d + 2)
    start, goal, h0, L0 = q[:d], q[d:2 * d], q[2 * d], q[2 * d + 1]
    X = ca.reshape(x, d, n)
    P = ca.horzcat(start, X, goal)
    D = P[:, 1:] - P[:, :-1]                        # d x (N - 1)
    D2 = D[:, 1:] - D[:, :-1]                       # d x (N - 2)
    field = safe_zone.field
    log_u = float(np.log(safe_zone.u_safe))
    U_points = field.expr(X)                        # 1 x n
    f = w_s * ca.sumsqr(D2) / h0 ** 3 + w_l * (N - 1) * ca.sumsqr(D) / L0
    if w_f > 0:
        f = f + w_f * h0 * ca.sum2(U_points) / safe_zone.u_safe
    g_parts = [(ca.log(U_points) - log_u).T]
    if k > 0:
        Q = ca.horzcat(*[P[:, :-1] + t * D for t in np.arange(1, k + 1) / (k + 1)])   # d x k(N - 1)
        g_parts.append((ca.log(field.expr(Q)) - log_u).T)
    g_parts.append((ca.sum1(D ** 2) / h0 ** 2).T)
    g = ca.vertcat(*g_parts)
    nlp = {"x": x, "p": q, "f": f, "g": g}
    fun = ca.Function("smoothing_fg", [x, q], [f, g], ["x", "p"], ["f", "g"])
    return SmoothingProblem(nlp=nlp, points=N, dimension=d, samples_per_segment=k, functions=fun)
