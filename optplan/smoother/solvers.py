"""The NLP methods the smoother can use, each registered only where its CasADi plugin loads.

One entry per name: the :func:`casadi.nlpsol` plugin and its options (printing silenced, iteration limit, tolerance
and time cap from :class:`SmootherSettings`). ``sqpmethod`` with OSQP needs a convex QP: OSQP rejects the
indefinite exact Hessian of the field constraints, and CasADi 3.8's ``eigen-reflect``/``eigen-clip``
convexification stops silently on this program (one dense block), ``regularize`` hits the iteration limit. So that
method takes the exact Hessian of the cost alone (by AD; positive definite) and leaves the constraints' curvature
out of the QP: a sequential convex programme, still with the exact constraint Jacobian. ``blocksqp`` is not
registered: it needs the HSL MA27 library, which the CasADi wheel does not ship. ``fatrop`` takes no
``hess_lag``: it gets CasADi's own exact Hessian of the (unexpanded, or with ``expand`` the expanded) program.

**Which ones work.** Measured on the ten shipped point-to-point scenes (default settings, N = 100, the auto
planner's path, each program built afresh; CasADi 3.8.2 on the shared 2-core machine while other jobs ran):
IPOPT smooths all ten, keeping the clearance, in 0.4-6.2 s (build included; 12-77 iterations). FATROP converges on
all ten too, but in 2.0-24 s (4-60 times IPOPT) and it cannot be held to the time cap (below). ``sqpmethod-osqp``
converges on five (9-29 s) and runs into the cap or its iteration limit on the others; ``sqpmethod-qrqp`` converges
on one (rotorpy-double-pillar) and on the others reaches the cap (each QP takes qrqp hundreds of active-set
iterations: 2-3 SQP iterations in 30 s) or stops with ``Search_Direction_Becomes_Too_Small``. So IPOPT is
offered, the other three are *experimental* (:data:`EXPERIMENTAL`, each with why): :func:`available_solvers`
leaves them out unless asked, the command line lists them apart; they still run when named.

**The time cap.** Every solve stops at ``SmootherSettings.max_time_s``: IPOPT and ``sqpmethod`` call the
smoother's iteration callback (nlpsol's ``iteration_callback``), which asks them to stop once the clock passes the
deadline (return status ``User_Requested_Stop``), and IPOPT has its own ``max_wall_time`` besides; a QP inside one
SQP iteration cannot be interrupted, so qrqp's QPs are capped at :data:`QRQP_MAX_ITER` iterations (OSQP's at
20,000; CasADi's OSQP takes no ``time_limit``). FATROP calls no callback and has no time option: its caps are its
iteration limit and the smoother's check of the clock between rounds.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from apf.plugins import Registry

__all__ = ["EXPERIMENTAL", "NLPMethod", "QRQP_MAX_ITER", "SOLVERS", "available_solvers"]

log = logging.getLogger(__name__)

QRQP_MAX_ITER = 50
"""Active-set iterations of one qrqp QP inside ``sqpmethod-qrqp`` (qrqp's default 1,000 took 46 s for one QP of the
smoother's N = 100 program on paper-3d, 200 took 10-35 s on the loaded machine; a QP cannot be interrupted by the
time cap, so this bounds how far past it a solve runs)."""

EXPERIMENTAL: dict[str, str] = {
    "fatrop": "converges on the shipped scenes but takes 4-60 times IPOPT's time (2-24 s) and cannot be stopped at "
              "the time cap (it calls no iteration callback and has no time option: only its iteration limit and "
              "the check between rounds hold it)",
    "sqpmethod-qrqp": "converges on 1 of the 10 shipped scenes: on the others it reaches the time cap (each of its "
                      "QPs takes hundreds of active-set iterations) or stops with Search_Direction_Becomes_Too_Small",
    "sqpmethod-osqp": "converges on 5 of the 10 shipped scenes, in 9-29 s: on the others it reaches the time cap or "
                      "its iteration limit (Maximum_Iterations_Exceeded on paper-3d)",
}
"""Solvers that load but do not work on the shipped scenes, and why (measured; see the module docstring)."""


@dataclass(frozen=True)
class NLPMethod:
    """A smoother solver (the protocol of :data:`SOLVERS`): a CasADi ``nlpsol`` plugin and how it is driven."""

    plugin: str
    """The :func:`casadi.nlpsol` plugin."""
    qp: str | None
    """The ``conic`` plugin of its QPs (an SQP method's), else ``None``."""
    options: Callable[[int, float, float], dict[str, Any]]
    """``options(max_iter, tol, max_time_s)``: the plugin's options, silenced."""
    cost_hessian: bool = False
    """Takes the cost's Hessian alone (a convex QP) instead of the Lagrangian's."""
    hessian_upper: bool = False
    """Takes the upper triangle of the Lagrangian's Hessian (IPOPT)."""
    hess_lag: bool = True
    """Accepts nlpsol's ``hess_lag`` option (fatrop does not)."""
    jac_g: bool = False
    """Accepts nlpsol's ``jac_g`` option (IPOPT)."""
    calls_back: bool = True
    """Calls nlpsol's ``iteration_callback`` every iteration (the time cap's hook)."""


def _ipopt(max_iter: int, tol: float, max_time_s: float) -> dict[str, Any]:
    # Warm-started from the planner's path, which is feasible (relaxed bounds) and near the optimum, without
    # multipliers: a small fixed barrier (mu_init 1e-3) decreased monotonically converges in 8-25 iterations on
    # the shipped scenes. The adaptive strategy wandered from that start on rotorpy-grid-forest (steps of 58 m,
    # Hessian regularisation up to 1e14, then the restoration phase: 168 iterations at N = 100).
    return {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": max_iter,
            "ipopt.tol": tol, "ipopt.acceptable_tol": 10 * tol, "ipopt.mu_strategy": "monotone",
            "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-3, "ipopt.max_wall_time": max_time_s}


def _sqp(qp: str, qp_options: dict[str, Any], extra: dict[str, Any] | None = None
         ) -> Callable[[int, float, float], dict[str, Any]]:
    def options(max_iter: int, tol: float, max_time_s: float) -> dict[str, Any]:  # the cap: the iteration callback's
        opts = {"print_time": False, "print_header": False, "print_iteration": False, "print_status": False,
                "max_iter": max_iter, "tol_pr": tol, "tol_du": tol, "qpsol": qp,
                "qpsol_options": {"error_on_fail": False, **qp_options}}
        opts.update(extra or {})
        return opts
    return options


def _fatrop(max_iter: int, tol: float, max_time_s: float) -> dict[str, Any]:
    return {"print_time": False, "structure_detection": "none", "fatrop.print_level": 0,
            "fatrop.max_iter": max_iter, "fatrop.tol": tol}


SOLVERS: Registry[NLPMethod] = Registry("smoother solver", {
    "ipopt": NLPMethod("ipopt", None, _ipopt, hessian_upper=True, jac_g=True),
    "sqpmethod-qrqp": NLPMethod("sqpmethod", "qrqp", _sqp("qrqp", {
        "print_iter": False, "print_header": False, "print_info": False, "max_iter": QRQP_MAX_ITER})),
    "sqpmethod-osqp": NLPMethod("sqpmethod", "osqp", _sqp("osqp", {
        "osqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7, "max_iter": 20000, "polish": True}}),
        cost_hessian=True),
    "fatrop": NLPMethod("fatrop", None, _fatrop, hess_lag=False, calls_back=False),
})
"""The smoother's NLP methods by name (a new one: one :class:`NLPMethod` line here, or ``SOLVERS.register``)."""


def _loads(m: NLPMethod) -> bool:
    import casadi as ca

    try:
        return ca.has_nlpsol(m.plugin) and (m.qp is None or ca.has_conic(m.qp))
    except RuntimeError as e:   # a plugin whose shared library is missing raises while loading
        log.debug("plugin %s does not load: %s", m.plugin, e)
        return False


@functools.cache
def available_solvers(*, experimental: bool = False) -> tuple[str, ...]:
    """Names of the smoother's solvers whose CasADi plugins (NLP and, where used, QP) load here and that work on
    the shipped scenes; with ``experimental`` also those that load but do not (:data:`EXPERIMENTAL`)."""
    return tuple(name for name, m in SOLVERS.items() if _loads(m) and (experimental or name not in EXPERIMENTAL))
