"""PIQP (a proximal interior-point method on the sparse KKT system) on the sparse matrices directly: set up once,
the right-hand sides updated for a re-solve. Like CLARABEL it certifies infeasibility; it needs no cvxpy."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
import piqp

from optplan.errors import SolverError
from optplan.minsnap.backends import QPSolution, QPStatus

if TYPE_CHECKING:
    from optplan.minsnap.qp import SnapQP

DEFAULTS = {"eps_abs": 1e-8, "eps_rel": 1e-9, "max_iter": 250}
"""PIQP's settings here (its own defaults); the user's options are merged over them."""

_STATUS = {piqp.PIQP_SOLVED: QPStatus.OPTIMAL, piqp.PIQP_PRIMAL_INFEASIBLE: QPStatus.INFEASIBLE}


class Backend:
    """``piqp.SparseSolver`` on ``(1/2) x^T (2P) x  s.t.  A x = b,  G x <= h``; ``options`` set its settings."""

    def __init__(self, qp: SnapQP, name: str, options: dict[str, Any]):
        self.qp, self.name = qp, name
        self.solver = piqp.SparseSolver()
        for key, value in (DEFAULTS | options).items():
            if not hasattr(self.solver.settings, key):
                raise SolverError(f"PIQP has no setting {key!r}")
            setattr(self.solver.settings, key, value)
        self.solver.setup(2 * qp.P.tocsc(), np.zeros(qp.A.shape[1]), qp.A.tocsc(), qp.b, qp.G.tocsc(), None,
                          qp.rhs(qp.durations))

    def solve(self, h: np.ndarray) -> QPSolution:
        t0 = time.perf_counter()
        self.solver.update(h_u=h)
        status = self.solver.solve()
        res = self.solver.result
        return QPSolution(_STATUS.get(status, QPStatus.STOPPED), np.array(res.x), self.name, status.name,
                          int(res.info.iter), time.perf_counter() - t0)

    def reset(self) -> None:
        """PIQP starts every solve from its own initial point: nothing to forget."""
