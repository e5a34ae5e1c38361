"""QP backends of the minimum-snap stage: one module each, behind one protocol and one registry.

A backend solves the QP of :class:`~optplan.minsnap.qp.SnapQP` (``min x^T P x  s.t.  A x = b,  G x <= h``) for
new right-hand sides ``h`` (a uniform time scaling changes only those), set up once per problem and warm-started
where its method allows. Every backend answers with a :class:`QPSolution` whose :class:`QPStatus` is one of four
outcomes, the solver's own words kept in :attr:`QPSolution.detail`.

Adding a solver is one module here (a class ``Backend`` with the :class:`QPBackend` protocol) and one line of
:data:`REGISTRY` (an :class:`apf.plugins.Registry`, the idiom of every family of plug-ins); any other name is a
cvxpy solver (``cvxpy_family.py``).

>>> from optplan.minsnap.backends import BackendSet, available_qp_solvers
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from apf.plugins import Line, Registry
from optplan.errors import SolverError

if TYPE_CHECKING:
    from optplan.minsnap.qp import SnapQP

__all__ = ["ACTIVE_SET", "BACKEND_ERRORS", "BackendSet", "QPBackend", "QPSolution", "QPStatus", "REGISTRY",
           "available_qp_solvers", "fallback_solvers", "is_registered"]

log = logging.getLogger(__name__)

ACTIVE_SET = "ACTIVE-SET"
"""Name of the banded active-set solver (the default)."""


REGISTRY: Registry[Callable[[SnapQP, str, dict[str, Any]], QPBackend]] = Registry("QP backend", {
    ACTIVE_SET: Line(f"{__name__}.active_set:Backend"),
    "OSQP": Line(f"{__name__}.osqp_direct:Backend", requires="osqp"),
    "PIQP": Line(f"{__name__}.piqp_direct:Backend", requires="piqp"),
})
"""The backends that need no cvxpy, by solver name (imported on first use)."""

_CVXPY = Line(f"{__name__}.cvxpy_family:Backend", requires="cvxpy")
"""Every name not in :data:`REGISTRY`: a cvxpy solver."""

_CVXPY_QP = ("OSQP", "CLARABEL", "PIQP", "PROXQP", "DAQP", "QPALM", "HIGHS", "SCS", "CVXOPT", "ECOS", "GUROBI",
             "MOSEK", "CPLEX", "XPRESS", "COPT")
"""cvxpy solvers that take a QP (the ones also in :data:`REGISTRY` are solved natively)."""

BACKEND_ERRORS: tuple[type[BaseException], ...] = (SolverError, np.linalg.LinAlgError, ArithmeticError)
"""Exceptions of a numerical backend that the stage turns into a status instead of raising (each backend module
turns its library's own errors into :class:`~optplan.errors.SolverError`)."""


class QPStatus(StrEnum):
    """What a solve means for the feasibility loop of ``optplan/minsnap/solve.py``."""

    OPTIMAL = "optimal"
    """Solved to the solver's tolerance: checked densely like every solution."""
    INACCURATE = "optimal_inaccurate"
    """Solved, to a lower accuracy than asked: checked densely like every solution."""
    INFEASIBLE = "infeasible"
    """The solver certified (primal) infeasibility: only slowing down can help."""
    STOPPED = "stopped"
    """The solver stopped short (iteration or time limit, cycling, singular working set, numerical error): it says
    nothing about the problem, so another solver is tried on the same one."""

    @property
    def solved(self) -> bool:
        return self in (QPStatus.OPTIMAL, QPStatus.INACCURATE)


@dataclass(frozen=True)
class QPSolution:
    """One solve by one backend."""

    status: QPStatus
    x: np.ndarray | None
    """The coefficients; set exactly when :attr:`status` is solved (then finite)."""
    solver: str
    """The solver's name, as given to :class:`BackendSet`."""
    detail: str = ""
    """The solver's own status words (e.g. ``"maximum iterations reached"``, ``"cycling"``)."""
    iterations: int | None = None
    solve_s: float = 0.0
    """Seconds in the solve (a lazy set-up included)."""

    def __post_init__(self) -> None:
        ok = self.x is not None and bool(np.all(np.isfinite(self.x)))
        if self.status.solved and not ok:     # a solver that says solved but gives no finite point stopped short
            object.__setattr__(self, "status", QPStatus.STOPPED)
            object.__setattr__(self, "detail", f"{self.detail or 'solved'} without a finite solution")
        if not self.status.solved:
            object.__setattr__(self, "x", None)

    def __str__(self) -> str:
        return self.status.value + (f" ({self.detail})" if self.detail and self.detail != self.status.value else "")


class QPBackend(Protocol):
    """A QP solver bound to one :class:`~optplan.minsnap.qp.SnapQP`.

    The constructor ``Backend(qp, name, options)`` sets the solver up (``options``: its keyword arguments, checked
    by the solver); :meth:`solve` may be called many times with new right-hand sides.
    """

    def solve(self, h: np.ndarray) -> QPSolution:
        """Solve ``min x^T P x  s.t.  A x = b,  G x <= h``."""
        ...

    def reset(self) -> None:
        """Forget warm-start state (the next solve starts cold, its set-up included)."""
        ...


def is_registered(name: str) -> bool:
    """Whether ``name`` is a backend of :data:`REGISTRY` whose package is installed (known without cvxpy)."""
    return name in REGISTRY.names and REGISTRY.installed(name)


@functools.cache
def available_qp_solvers() -> tuple[str, ...]:
    """Names of the QP solvers: the registered backends, then the installed cvxpy solvers that take a QP.

    Cached: what is installed does not change while the process runs, and cvxpy's check costs milliseconds (its
    import half a second: the registered ones are known without it, :func:`is_registered`)."""
    import cvxpy as cp

    installed = set(cp.installed_solvers())  # type: ignore[no-untyped-call]  # cvxpy leaves it unannotated
    native = tuple(name for name in REGISTRY if is_registered(name))
    return native + tuple(s for s in _CVXPY_QP if s in installed and s not in native)


def fallback_solvers(solver: str) -> tuple[str, ...]:
    """Solvers to try, in order, when ``solver`` stops short: CLARABEL (interior point, certifies infeasibility)
    and the active-set method, whichever of them ``solver`` is not and is installed."""
    return tuple(s for s in ("CLARABEL", ACTIVE_SET) if s != solver and s in available_qp_solvers())


def _backend_class(name: str) -> Callable[[SnapQP, str, dict[str, Any]], QPBackend]:
    backend: Callable[[SnapQP, str, dict[str, Any]], QPBackend] = (REGISTRY[name] if is_registered(name)
                                                                   else _CVXPY.load())
    return backend


class BackendSet:
    """The backends of one QP, each set up on first use and kept for its re-solves (warm starts).

    A backend is kept per solver name and options: the stage's solver with the user's options, and the fallbacks
    of :func:`fallback_solvers` with their defaults.
    """

    def __init__(self, qp: SnapQP):
        self.qp = qp
        self._backends: dict[tuple[str, tuple[tuple[str, Any], ...]], QPBackend] = {}

    def prepare(self, name: str, options: Mapping[str, Any] | None = None) -> float:
        """Set ``name`` up with ``options`` (cvxpy canonicalisation, OSQP set-up ...) now; returns seconds."""
        t0 = time.perf_counter()
        self.backend(name, options)
        return time.perf_counter() - t0

    def backend(self, name: str, options: Mapping[str, Any] | None = None) -> QPBackend:
        key = (name, tuple(sorted((options or {}).items())))
        if key not in self._backends:
            self._backends[key] = _backend_class(name)(self.qp, name, dict(options or {}))
        return self._backends[key]

    def solve(self, durations: np.ndarray, name: str, options: Mapping[str, Any] | None = None) -> QPSolution:
        """Solve the QP for uniformly scaled ``durations`` with ``name``. A backend failure raises one of
        :data:`BACKEND_ERRORS`."""
        h = self.qp.rhs(durations)
        return self.backend(name, options).solve(h)

    def reset(self) -> None:
        """Forget every backend's warm start."""
        for backend in self._backends.values():
            backend.reset()
