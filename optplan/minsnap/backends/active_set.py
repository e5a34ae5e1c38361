"""The banded active-set backend (the default): exact KKT solves, the working set warm-started across re-solves
(the method: ``optplan/minsnap/active_set.py``)."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

from optplan.minsnap.active_set import BandedActiveSet
from optplan.minsnap.backends import QPSolution, QPStatus

if TYPE_CHECKING:
    from optplan.minsnap.qp import SnapQP


class Backend:
    """:class:`~optplan.minsnap.active_set.BandedActiveSet` on the QP; ``options``: ``tol``, ``max_iter``."""

    def __init__(self, qp: SnapQP, name: str, options: dict[str, Any]):
        self.qp, self.name, self.options = qp, name, options
        var_block = np.arange(qp.A.shape[1]) // (3 * qp.n)
        self.method = BandedActiveSet(2 * qp.P, qp.A, qp.G, var_block, qp.seg)

    def solve(self, h: np.ndarray) -> QPSolution:
        t0 = time.perf_counter()
        res = self.method.solve(self.qp.b, h, **self.options)
        status = QPStatus.OPTIMAL if res.status == "optimal" else QPStatus.STOPPED
        detail = "" if res.status == "optimal" else f"no KKT point: {res.status}"
        return QPSolution(status, res.x, self.name, detail, res.iterations, time.perf_counter() - t0)

    def reset(self) -> None:
        self.method.last_working_set = np.zeros(0, dtype=int)
