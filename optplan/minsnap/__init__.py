"""Minimum-snap trajectories: a QP with corridor and PX4-style limits (a banded active-set method by default,
direct OSQP, or any cvxpy QP solver), a direct KKT solve for the equality-only problem, and a dense feasibility
check by exact geometry and differential flatness.

>>> from optplan.minsnap import minimum_snap, MinsnapSettings

The names are imported from their submodules on first use (PEP 562), the QP backends with them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from optplan.minsnap.basis import solve_unconstrained
    from optplan.minsnap.feasibility import FeasibilityReport, check_feasibility, flat_outputs
    from optplan.minsnap.qp import available_qp_solvers
    from optplan.minsnap.solve import MinsnapResult, MinsnapSettings, MinsnapStatus, minimum_snap

__all__ = ["FeasibilityReport", "MinsnapResult", "MinsnapSettings", "MinsnapStatus", "available_qp_solvers",
           "check_feasibility", "flat_outputs", "minimum_snap", "solve_unconstrained"]

_SUBMODULES = {
    "basis": ("solve_unconstrained",),
    "feasibility": ("FeasibilityReport", "check_feasibility", "flat_outputs"),
    "qp": ("available_qp_solvers",),
    "solve": ("MinsnapResult", "MinsnapSettings", "MinsnapStatus", "minimum_snap"),
}
_LAZY = {name: f"{__name__}.{module}" for module, names in _SUBMODULES.items() for name in names}


def __getattr__(name: str) -> object:
    """Import a public name from its submodule on first access (and keep it)."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
