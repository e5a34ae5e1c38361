"""OSQP on the sparse matrices directly (no cvxpy), set up once and warm-started across re-solves."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
import osqp
import scipy.sparse as sp

from optplan.errors import SolverError
from optplan.minsnap.backends import QPSolution, QPStatus

if TYPE_CHECKING:
    from optplan.minsnap.qp import SnapQP

DEFAULTS = {"eps_abs": 1e-5, "eps_rel": 1e-5, "eps_prim_inf": 1e-5, "max_iter": 10000, "polishing": True,
            "warm_starting": True, "verbose": False, "time_limit": 2.0}
"""OSQP's settings here; the user's options are merged over them (the exact projection and the dense check follow
every solve)."""

_STATUS = {"solved": QPStatus.OPTIMAL, "solved inaccurate": QPStatus.INACCURATE,
           "primal infeasible": QPStatus.INFEASIBLE, "primal infeasible inaccurate": QPStatus.INFEASIBLE}


class Backend:
    """OSQP with ``DEFAULTS | options``; ``A x = b`` and ``G x <= h`` as one constraint block ``l <= M x <= u``."""

    def __init__(self, qp: SnapQP, name: str, options: dict[str, Any]):
        self.qp, self.name, self.settings = qp, name, DEFAULTS | options
        self._solver: osqp.OSQP | None = None
        self._warm: tuple[np.ndarray, np.ndarray] | None = None
        self._setup()

    def _setup(self) -> osqp.OSQP:
        qp = self.qp
        h = qp.rhs(qp.durations)
        solver = osqp.OSQP()
        try:
            solver.setup(sp.triu(2 * qp.P, format="csc"), np.zeros(qp.P.shape[0]),
                         sp.vstack([qp.A, qp.G], format="csc"), np.concatenate([qp.b, np.full(h.size, -np.inf)]),
                         np.concatenate([qp.b, h]), **self.settings)
        except osqp.OSQPException as e:
            raise SolverError(f"OSQP setup: {e}") from e
        self._solver = solver
        return solver

    def solve(self, h: np.ndarray) -> QPSolution:
        t0 = time.perf_counter()
        solver = self._solver or self._setup()
        try:
            solver.update(u=np.concatenate([self.qp.b, h]))
            if self._warm is not None:
                solver.warm_start(x=self._warm[0], y=self._warm[1])
            res = solver.solve(raise_error=False)
        except osqp.OSQPException as e:
            raise SolverError(f"OSQP: {e}") from e
        words = str(res.info.status)
        solution = QPSolution(_STATUS.get(words, QPStatus.STOPPED), None if res.x is None else np.array(res.x),
                              self.name, words, int(res.info.iter), time.perf_counter() - t0)
        if solution.status.solved:
            self._warm = (np.array(res.x), np.array(res.y))
        return solution

    def reset(self) -> None:
        self._solver, self._warm = None, None
