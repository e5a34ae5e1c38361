"""A primal-dual active-set method for the minimum-snap QP on its block-banded KKT system (scipy SuperLU).

The QP of :class:`~optplan.minsnap.qp.SnapQP` has few active inequalities at a sensible time allocation (a few
corridor rows at corners, a few limit rows), while first-order methods (ADMM) need hundreds to thousands of
iterations on it. Each step here solves the equality-constrained QP on a working set ``W`` exactly::

    minimise    (1/2) x^T P x
    subject to  A x = b,   G_W x = h_W

through the KKT system ``[[P, A^T, G_W^T], [A, 0, 0], [G_W, 0, 0]] [x; nu; lam] = [0; b; h_W]``, with the unknowns
interleaved by segment so that it is banded and one LU factorisation costs time linear in the number of segments.
Then rows with a negative multiplier leave ``W`` and the most violated row of each segment joins it. The method
stops at a KKT point of the convex QP (``G x <= h`` within ``tol``, ``lam >= 0``, ``G_W x = h_W``), which is its
global minimum, or reports failure (singular working set, cycling, iteration limit) for a fallback solver.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["ActiveSetResult", "BandedActiveSet"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ActiveSetResult:
    """Outcome of :meth:`BandedActiveSet.solve`."""

    status: str
    """``"optimal"`` (a KKT point), ``"singular"``, ``"cycling"`` or ``"iteration_limit"``."""
    x: np.ndarray | None
    """Primal solution (None unless optimal)."""
    working_set: np.ndarray
    """Indices of the inequality rows held at equality at the end."""
    iterations: int
    """KKT solves."""
    max_violation: float
    """Largest ``G x - h`` at the end (normalised rows)."""


class BandedActiveSet:
    """Active-set solver for ``min (1/2) x^T P x  s.t.  A x = b,  G x <= h`` with block-banded structure.

    Parameters
    ----------
    P : sparse (nv, nv)
        Symmetric positive semidefinite, positive definite on the null space of ``A``.
    A : sparse (me, nv)
        Equality rows.
    G : sparse (mi, nv)
        Inequality rows.
    var_block : int array (nv,)
        Block (segment) of each unknown.
    ineq_block : int array (mi,)
        Block of each inequality row (every column of the row lies in that block).
    """

    def __init__(self, P: sp.spmatrix, A: sp.spmatrix, G: sp.spmatrix, var_block: np.ndarray,
                 ineq_block: np.ndarray):
        self.nv = P.shape[0]
        self.me = A.shape[0]
        self.G = sp.csr_matrix(G)
        self.ineq_block = np.asarray(ineq_block)
        A = sp.csr_matrix(A)
        eq_block = np.maximum.reduceat(var_block[A.indices], A.indptr[:-1]) if A.nnz else np.zeros(0, int)
        self._key_base = np.concatenate([2 * var_block, 2 * eq_block + 1])
        Pc, Ac = sp.coo_matrix(P), A.tocoo()
        nv = self.nv
        self._rows = np.concatenate([Pc.row, Ac.row + nv, Ac.col])
        self._cols = np.concatenate([Pc.col, Ac.col, Ac.row + nv])
        self._vals = np.concatenate([Pc.data, Ac.data, Ac.data])
        self.last_working_set = np.zeros(0, dtype=int)

    def _kkt_solve(self, W: np.ndarray, b: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nv, me = self.nv, self.me
        GW = self.G[W].tocoo()
        N = nv + me + W.size
        off = nv + me
        rows = np.concatenate([self._rows, GW.row + off, GW.col])
        cols = np.concatenate([self._cols, GW.col, GW.row + off])
        vals = np.concatenate([self._vals, GW.data, GW.data])
        key = np.concatenate([self._key_base, 2 * self.ineq_block[W] + 1])
        perm = np.argsort(key, kind="stable")
        inv = np.empty_like(perm)
        inv[perm] = np.arange(N)
        K = sp.csc_matrix((vals, (inv[rows], inv[cols])), shape=(N, N))
        rhs = np.concatenate([np.zeros(nv), b, h[W]])
        lu = spla.splu(K, permc_spec="NATURAL")
        sol = lu.solve(rhs[perm])[inv]
        if not np.all(np.isfinite(sol)):
            raise RuntimeError("non-finite KKT solution")
        return sol[:nv], sol[off:]

    def solve(self, b: np.ndarray, h: np.ndarray, working_set: np.ndarray | None = None, *, tol: float = 1e-9,
              max_iter: int = 60) -> ActiveSetResult:
        """Solve for right-hand sides ``b`` and ``h``, starting from ``working_set`` (default: the last one).

        ``tol`` is the primal tolerance on the normalised rows (relative to ``max(1, |h|)``); a multiplier below
        ``-tol * max(1, max |lam|)`` counts as negative.
        """
        W = np.unique(self.last_working_set if working_set is None else np.asarray(working_set, dtype=int))
        seen: set[bytes] = set()
        scale = tol * np.maximum(1.0, np.abs(h))
        viol_max = np.inf
        for it in range(1, max_iter + 1):
            key = W.tobytes()
            if key in seen:
                return ActiveSetResult("cycling", None, W, it - 1, viol_max)
            seen.add(key)
            try:
                x, lam = self._kkt_solve(W, b, h)
            except RuntimeError as e:   # singular working set (more active rows than freedom) or breakdown
                log.debug("active set: KKT solve failed with %d rows: %s", W.size, e)
                return ActiveSetResult("singular", None, W, it, viol_max)
            viol = self.G @ x - h
            viol_max = float(viol.max()) if viol.size else 0.0
            neg = lam < -tol * max(1.0, float(np.abs(lam).max()) if lam.size else 1.0)
            bad = np.nonzero(viol > scale)[0]
            if not bad.size and not neg.any():
                self.last_working_set = W
                return ActiveSetResult("optimal", x, W, it, viol_max)
            W = W[~neg]
            if bad.size:
                order = bad[np.argsort(-viol[bad], kind="stable")]
                _, first = np.unique(self.ineq_block[order], return_index=True)
                W = np.union1d(W, order[first])
        return ActiveSetResult("iteration_limit", None, W, max_iter, viol_max)
