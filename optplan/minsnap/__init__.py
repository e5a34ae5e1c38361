"""Minimum-snap trajectories: a QP with corridor and PX4-style limits (a banded active-set method by default,
direct OSQP or PIQP, or any cvxpy QP solver: one backend module each, ``optplan/minsnap/backends/``), a direct
KKT solve for the equality-only problem, and a dense feasibility check by exact geometry and differential flatness.

>>> from optplan.minsnap import minimum_snap, MinsnapSettings

The names are imported from their submodules on first use (PEP 562), the QP backends with them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from apf.plugins import lazy_names

if TYPE_CHECKING:
    from optplan.minsnap.backends import available_qp_solvers
    from optplan.minsnap.basis import solve_unconstrained
    from optplan.minsnap.feasibility import FeasibilityReport, check_feasibility, flat_outputs
    from optplan.minsnap.settings import MinsnapSettings
    from optplan.minsnap.solve import MinsnapResult, MinsnapStatus, minimum_snap

__all__ = ["FeasibilityReport", "MinsnapResult", "MinsnapSettings", "MinsnapStatus", "available_qp_solvers",
           "check_feasibility", "flat_outputs", "minimum_snap", "solve_unconstrained"]

_SUBMODULES = {
    "basis": ("solve_unconstrained",),
    "feasibility": ("FeasibilityReport", "check_feasibility", "flat_outputs"),
    "backends": ("available_qp_solvers",),
    "settings": ("MinsnapSettings",),
    "solve": ("MinsnapResult", "MinsnapStatus", "minimum_snap"),
}
__getattr__, __dir__ = lazy_names(__name__, _SUBMODULES, globals())
