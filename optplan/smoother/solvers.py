"""The NLP methods the smoother can use, each registered only where its CasADi plugin loads.

One entry per name: the :func:`casadi.nlpsol` plugin and its options (printing silenced, iteration limit and
tolerance from :class:`SmootherSettings`). ``sqpmethod`` with OSQP needs a convex QP: OSQP rejects the
indefinite exact Hessian of the field constraints, and CasADi 3.8's ``eigen-reflect``/``eigen-clip``
convexification stops silently on this program (one dense block), ``regularize`` hits the iteration limit. So that
method takes the exact Hessian of the cost alone (by AD; positive definite) and leaves the constraints' curvature
out of the QP: a sequential convex programme, still with the exact constraint Jacobian. ``blocksqp`` is not
registered: it needs the HSL MA27 library, which the CasADi wheel does not ship. ``fatrop`` takes no
``hess_lag``: it gets CasADi's own exact Hessian of the (unexpanded, or with ``expand`` the expanded) program.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

__all__ = ["accepts_hess_lag", "available_solvers", "hessian_upper", "solver_options", "solver_plugin",
           "uses_cost_hessian"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Method:
    plugin: str
    qp: str | None
    options: Callable[[int, float], dict]
    cost_hessian: bool = False
    hessian_upper: bool = False     # takes the upper triangle of the Lagrangian's Hessian (IPOPT)
    hess_lag: bool = True           # the plugin accepts nlpsol's ``hess_lag`` option (fatrop does not)


def _ipopt(max_iter: int, tol: float) -> dict:
    # Warm-started from the planner's path, which is feasible (relaxed bounds) and near the optimum, without
    # multipliers: a small fixed barrier (mu_init 1e-3) decreased monotonically converges in 8-25 iterations on
    # the shipped scenes. The adaptive strategy wandered from that start on rotorpy-grid-forest (steps of 58 m,
    # Hessian regularisation up to 1e14, then the restoration phase: 168 iterations at N = 100).
    return {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": max_iter,
            "ipopt.tol": tol, "ipopt.acceptable_tol": 10 * tol, "ipopt.mu_strategy": "monotone",
            "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-3}


def _sqp(qp: str, qp_options: dict, extra: dict | None = None) -> Callable[[int, float], dict]:
    def options(max_iter: int, tol: float) -> dict:
        opts = {"print_time": False, "print_header": False, "print_iteration": False, "print_status": False,
                "max_iter": max_iter, "tol_pr": tol, "tol_du": tol, "qpsol": qp,
                "qpsol_options": {"error_on_fail": False, **qp_options}}
        opts.update(extra or {})
        return opts
    return options


def _fatrop(max_iter: int, tol: float) -> dict:
    return {"print_time": False, "structure_detection": "none", "fatrop.print_level": 0,
            "fatrop.max_iter": max_iter, "fatrop.tol": tol}


_METHODS: dict[str, _Method] = {
    "ipopt": _Method("ipopt", None, _ipopt, hessian_upper=True),
    "sqpmethod-qrqp": _Method("sqpmethod", "qrqp", _sqp("qrqp", {"print_iter": False, "print_header": False,
                                                                 "print_info": False})),
    "sqpmethod-osqp": _Method("sqpmethod", "osqp", _sqp(
        "osqp", {"osqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7, "max_iter": 20000,
                          "polish": True}}), cost_hessian=True),
    "fatrop": _Method("fatrop", None, _fatrop, hess_lag=False),
}


def _loads(m: _Method) -> bool:
    try:
        return ca.has_nlpsol(m.plugin) and (m.qp is None or ca.has_conic(m.qp))
    except RuntimeError as e:   # a plugin whose shared library is missing raises while loading
        log.debug("plugin %s does not load: %s", m.plugin, e)
        return False


@functools.cache
def available_solvers() -> tuple[str, ...]:
    """Names of the smoother's solvers whose CasADi plugins (NLP and, where used, QP) load here."""
    return tuple(name for name, m in _METHODS.items() if _loads(m))


def solver_plugin(name: str) -> str:
    """The :func:`casadi.nlpsol` plugin behind ``name``."""
    return _METHODS[name].plugin


def solver_options(name: str, max_iter: int, tol: float) -> dict:
    """The plugin options of ``name`` (silent, with the given iteration limit and tolerance)."""
    return _METHODS[name].options(max_iter, tol)


def uses_cost_hessian(name: str) -> bool:
    """True when ``name`` takes the cost's Hessian alone (a convex QP) instead of the Lagrangian's."""
    return _METHODS[name].cost_hessian


def hessian_upper(name: str) -> bool:
    """True when ``name``'s plugin takes the upper triangle of the Lagrangian's Hessian, False for the full one."""
    return _METHODS[name].hessian_upper


def accepts_hess_lag(name: str) -> bool:
    """True when ``name``'s plugin takes a user Hessian of the Lagrangian (``hess_lag``); else CasADi derives it."""
    return _METHODS[name].hess_lag
