"""Every other QP solver through cvxpy: the problem built once with ``cp.Parameter`` right-hand sides, so that a
re-solve skips canonicalisation."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import cvxpy as cp
import numpy as np
from cvxpy.atoms.affine.wraps import psd_wrap
from cvxpy.atoms.quad_form import quad_form

from optplan.errors import SolverError
from optplan.minsnap.backends import QPSolution, QPStatus

if TYPE_CHECKING:
    from optplan.minsnap.qp import SnapQP

_STATUS = {cp.OPTIMAL: QPStatus.OPTIMAL, cp.OPTIMAL_INACCURATE: QPStatus.INACCURATE,
           cp.INFEASIBLE: QPStatus.INFEASIBLE, cp.INFEASIBLE_INACCURATE: QPStatus.INFEASIBLE}


class Backend:
    """cvxpy's solver ``name``; ``options`` go to ``Problem.solve``."""

    def __init__(self, qp: SnapQP, name: str, options: dict[str, Any]):
        self.qp, self.name, self.options = qp, name, options
        self.x = cp.Variable(qp.A.shape[1])
        self.h = cp.Parameter(qp.n_rows, value=qp.rhs(qp.durations))
        self.problem = cp.Problem(cp.Minimize(quad_form(self.x, psd_wrap(qp.P))),
                                  [qp.A @ self.x == qp.b, qp.G @ self.x <= self.h])
        try:
            self.problem.get_problem_data(name)
        except cp.error.SolverError as e:
            raise SolverError(f"cvxpy {name}: {e}") from e

    def solve(self, h: np.ndarray) -> QPSolution:
        t0 = time.perf_counter()
        self.h.value = h
        try:
            self.problem.solve(solver=self.name, **self.options)  # type: ignore[no-untyped-call]  # cvxpy: unannotated
        except cp.error.SolverError as e:
            raise SolverError(f"cvxpy {self.name}: {e}") from e
        words = str(self.problem.status)
        x = None if self.x.value is None else np.asarray(self.x.value, dtype=float)
        return QPSolution(_STATUS.get(words, QPStatus.STOPPED), x, self.name, words, None, time.perf_counter() - t0)

    def reset(self) -> None:
        """cvxpy solvers start cold on every solve here: nothing to forget."""
